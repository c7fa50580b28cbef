/// @file VolumeOptions.h
/// @brief The options every subcommand that reads a volume shares: grid name, raw layout,
/// polarity override; one place so they read and behave the same everywhere.
#pragma once

#include <CLI/CLI.hpp>

#include <vdbhatch/Volume.h>

namespace vdbhatch::cli {

struct VolumeOptions {
    std::string path;
    std::string grid;
    std::vector<std::size_t> dims;
    std::string type = "uint8";
    std::string endian = "little";
    std::vector<double> spacing;
    std::string polarity;

    /// Adds VOLUME and --grid, --dims, --type, --endian, --spacing, --polarity to @a cmd.
    void addTo(CLI::App& cmd);
    /// Checks the options and loads the volume, printing a warning for masked NaN/Inf voxels.
    Volume load() const;
    LoadOptions loadOptions() const;
};

}  // namespace vdbhatch::cli
