/// @file AtomicFile.h
/// @brief Output files that appear under their name only when complete: written to a
/// temporary name beside the target and renamed on commit, removed on failure or SIGINT.
#pragma once

#include <fstream>
#include <string>

namespace vdbhatch {

class AtomicFile {
public:
    /// Opens a temporary file beside @a path; throws Error(Output) if that directory cannot be
    /// written. Refuses @a path when it names the same file as @a mustDiffer (an input).
    explicit AtomicFile(const std::string& path, const std::string& mustDiffer = {});
    ~AtomicFile();
    AtomicFile(const AtomicFile&) = delete;
    AtomicFile& operator=(const AtomicFile&) = delete;

    std::ofstream& stream() { return mStream; }
    const std::string& temporaryPath() const { return mTemp; }
    const std::string& path() const { return mPath; }

    /// Flushes and checks every write succeeded (throws Error(Output), removing the file, if
    /// not); the file is complete but not yet under its name. A command with several outputs
    /// finishes all of them before it commits any, so one that fails leaves none behind.
    void finish();
    /// Finishes if not yet done, and renames onto the final name.
    void commit();

private:
    std::string mPath;
    std::string mTemp;
    std::ofstream mStream;
    bool mCommitted = false, mFinished = false;
};

/// A temporary path beside @a path that SIGINT/SIGTERM handlers remove, for writers that
/// need a file name instead of a stream (OpenVDB's io::File). Call once per output.
class TemporaryPath {
public:
    explicit TemporaryPath(const std::string& path, const std::string& mustDiffer = {});
    ~TemporaryPath();
    TemporaryPath(const TemporaryPath&) = delete;
    TemporaryPath& operator=(const TemporaryPath&) = delete;

    const std::string& temporary() const { return mTemp; }
    /// Renames the temporary file onto the final path.
    void commit();

private:
    std::string mPath;
    std::string mTemp;
    bool mCommitted = false;
};

/// Checks, before any work, that @a path can be written (its directory exists, it is not a
/// directory, it is not the file @a input); throws the error AtomicFile would.
void checkOutputPath(const std::string& path, const std::string& input = {});

/// Installs handlers for the terminating signals (SIGINT, SIGTERM, SIGHUP, SIGUSR1, ...) that
/// remove every live temporary file, then exit 128 + the signal (130 for SIGINT). Signals
/// ignored at start stay ignored. SIGKILL cannot be caught: its temporary file stays.
void installInterruptCleanup();

/// True when both paths name the same existing file (same device and inode).
bool sameFile(const std::string& a, const std::string& b);

/// For a command with two outputs: throws a usage Error "NAMES name the same file 'B'" when
/// @a a and @a b are the same path or the same existing file.
void checkDistinctOutputs(const std::string& a, const std::string& b, const std::string& names);

}  // namespace vdbhatch
