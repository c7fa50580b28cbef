/// @file VolumeOptions.h
/// @brief The options every subcommand that reads a volume shares: grid name, raw layout,
/// polarity override; one place so they read and behave the same everywhere.
#pragma once

#include <vdbhatch/geometry/Kernel.h>
#include <vdbhatch/io/VolumeFile.h>
#include <vdbhatch/util/Memory.h>

#include <CLI/CLI.hpp>
#include <functional>
#include <iosfwd>
#include <optional>

namespace vdbhatch::cli {

struct VolumeOptions {
    std::string path;
    std::string grid;
    std::vector<std::size_t> dims;
    std::string type = "uint8";
    std::string endian = "little";
    std::vector<double> spacing;
    std::string polarity;
    std::vector<double> crop;

    /// Adds VOLUME and --grid, --dims, --type, --endian, --spacing, --polarity and --crop to
    /// @a cmd.
    void addTo(CLI::App& cmd);
    /// Adds --crop alone, for commands that take the volume as an option (draw).
    void addCropTo(CLI::App& cmd);
    /// Checks the options and loads the volume, printing a warning for masked NaN/Inf voxels;
    /// one whose grid would pass @a memoryLimit (0: none) is refused as it is read. Commands
    /// without --memory-limit (info, import, probe) keep its default, so that a volume too
    /// large for the machine ends with exit 3, not with the system killing the process.
    Volume load(std::size_t memoryLimit = defaultMemoryLimit()) const;
    LoadOptions loadOptions() const;
};

/// Runs @a write on stdout when @a path is empty, otherwise on an AtomicFile at @a path (which
/// must not be @a input), committed when @a write returns.
void writeOutput(const std::string& path, const std::string& input,
                 const std::function<void(std::ostream&)>& write);

/// --kernel, for the commands that reconstruct derivatives.
struct KernelOption {
    std::string name;

    /// Adds --kernel to @a cmd; @a byDefault says what an absent option means.
    void addTo(CLI::App& cmd, const std::string& byDefault);
    /// Parses the name, so a bad one fails before any work; nothing when the option is absent.
    std::optional<KernelSpec> parse() const;
    /// The parsed kernel, or @a fallback for @a volume when the option is absent.
    KernelSpec resolve(const Volume& volume, KernelSpec (*fallback)(const Volume&)) const;
};

/// --memory-limit, for the commands that keep to a memory budget (issue 15).
struct MemoryOption {
    std::string text;

    /// @a effect says what the command does to keep the limit.
    void addTo(CLI::App& cmd, const std::string& effect =
                                  "the field cache evicts to stay under it, and the output is "
                                  "the same for any limit");
    /// The limit in bytes: the option's, or defaultMemoryLimit() when absent; checked first,
    /// so a bad size costs nothing.
    std::size_t bytes() const;
    /// Refuses (exit 3, as running out of memory does) when the process already holds more
    /// than @a limit, once @a what is loaded.
    static void checkHeld(std::size_t limit, const std::string& what);
};

}  // namespace vdbhatch::cli
