/// @file TestUtil.h
/// @brief Helpers shared by the test suites: the shared data folder, temporary directories,
/// and running the vdb_hatch program.
#pragma once

#include <string>

namespace vdbhatch::test {

/// ../shared/data relative to the project root, or "" when it is absent (tests skip then).
std::string sharedDataDir();

/// A fresh empty directory under the system temp dir, removed with its contents on exit.
class TempDir {
public:
    TempDir();
    ~TempDir();
    const std::string& path() const { return mPath; }
    std::string file(const std::string& name) const { return mPath + "/" + name; }

private:
    std::string mPath;
};

struct CommandResult {
    int exitCode = -1;
    std::string output;  ///< stdout and stderr together
};

/// Runs vdb_hatch with @a args (a shell-quoted string) and captures its output.
CommandResult runCli(const std::string& args);

bool fileExists(const std::string& path);
void writeFile(const std::string& path, const std::string& bytes);

}  // namespace vdbhatch::test
