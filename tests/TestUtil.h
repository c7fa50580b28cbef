/// @file TestUtil.h
/// @brief Helpers shared by the test suites: the shared data folder, temporary directories,
/// and running the vdb_hatch program.
#pragma once

#include <gtest/gtest.h>
#include <openvdb/openvdb.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/geometry/Kernel.h>
#include <vdbhatch/io/DenseVolume.h>

#include <cstring>
#include <string>
#include <vector>

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define VDBHATCH_TEST_ASAN 1
#endif
#endif

namespace vdbhatch::test {

/// Whether AddressSanitizer is in: its allocator, quarantine and shadow memory are not the
/// program's, and no memory figure of the program holds under it.
#if defined(__SANITIZE_ADDRESS__) || defined(VDBHATCH_TEST_ASAN)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

/// Whether the kernel offers transparent huge pages (not "never"), and whether the mapping
/// that holds @a address is advised to take them (VmFlags "hg" in /proc/self/smaps). Both
/// false where there is no such file.
bool transparentHugePagesOffered();
bool adviseHugePagesAt(const void* address);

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
/// Runs a shell command line and captures its output.
CommandResult runCommand(const std::string& command);

/// The scene the command-line suites share, made once per test process: `make torus
/// --half-width 5` and its strokes from `hatch --iso 0`, in a temporary directory.
struct TorusScene {
    std::string volume, strokes;
};
const TorusScene& torusScene();

/// Small .vdb files whose active box is huge (issue 18, rows 7 and 8), written with OpenVDB as
/// other tools would, each holding the torus of torusScene(). With active tiles: a 4096^3 root
/// tile of inside values at x = 4096 and a 128^3 one of outside values beside the torus, 7 x
/// 10^10 active voxels in 600 KB. Apart: a copy of the torus @a apart voxels away along x.
void writeTorusWithActiveTiles(const std::string& path);
void writeTwoToriApart(const std::string& path, int apart);

bool fileExists(const std::string& path);
void writeFile(const std::string& path, const std::string& bytes);
std::string readBytes(const std::string& path);
/// Names in @a dir, sorted, for checking that no temporary file was left behind.
std::vector<std::string> listDir(const std::string& dir);

/// The bytes of @a values in the given byte order.
template <typename T>
std::string encode(const std::vector<T>& values, Endian endian) {
    std::string out;
    for (const T& v : values) {
        char b[sizeof(T)];
        std::memcpy(b, &v, sizeof(T));
        if (endian == Endian::Big) {
            for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
        }
        out.append(b, sizeof(T));
    }
    return out;
}

/// Runs @a f, expects a vdbhatch::Error of @a kind, and returns its message.
template <typename F>
std::string errorMessage(F&& f, ErrorKind kind = ErrorKind::Input) {
    try {
        f();
    } catch (const Error& e) {
        EXPECT_EQ(static_cast<int>(e.kind()), static_cast<int>(kind)) << e.what();
        return e.what();
    } catch (const std::exception& e) {
        ADD_FAILURE() << "threw a non-vdbhatch exception: " << e.what();
        return {};
    }
    ADD_FAILURE() << "did not throw";
    return {};
}

inline ::testing::AssertionResult contains(const std::string& text, const std::string& part) {
    if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << "'" << text << "' does not contain '" << part << "'";
}

/// Every kernel of `--kernel`, Gaussians at two widths.
std::vector<KernelSpec> allKernels();

/// A noisy ball in a box of noise, dense as a scan is: values 120 - 5 r clamped to 10..110
/// (r voxels from @a centre), plus noise of +-4, at every voxel of 0..@a size - 1; the
/// iso-value 60 gives a sphere of radius 12.
openvdb::FloatGrid::Ptr noisyBallScan(int size, const openvdb::Vec3d& centre);

}  // namespace vdbhatch::test
