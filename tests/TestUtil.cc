#include "TestUtil.h"

#include <sys/stat.h>
#include <sys/wait.h>
#include <vdbhatch/geometry/Shapes.h>

#include <algorithm>
#include <array>
#include <cinttypes>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

namespace vdbhatch::test {

bool transparentHugePagesOffered() {
    std::ifstream thp("/sys/kernel/mm/transparent_hugepage/enabled");
    std::string modes;
    std::getline(thp, modes);
    return !modes.empty() && modes.find("[never]") == std::string::npos;
}

bool adviseHugePagesAt(const void* address) {
    const auto at = reinterpret_cast<std::uintptr_t>(address);
    std::ifstream smaps("/proc/self/smaps");
    std::string line;
    bool inside = false;
    while (std::getline(smaps, line)) {
        std::uintptr_t lo = 0, hi = 0;
        if (std::sscanf(line.c_str(), "%" SCNxPTR "-%" SCNxPTR, &lo, &hi) == 2 &&
            line.find(' ') != std::string::npos && line.find('-') < line.find(' ')) {
            inside = lo <= at && at < hi;
        } else if (inside && line.rfind("VmFlags:", 0) == 0) {
            return line.find(" hg") != std::string::npos;
        }
    }
    return false;
}

std::string sharedDataDir() {
    const std::string dir = std::string(VDBHATCH_SOURCE_DIR) + "/../shared/data";
    return std::filesystem::is_directory(dir) ? dir : std::string();
}

TempDir::TempDir() {
    std::string pattern =
        (std::filesystem::temp_directory_path() / "vdbhatch-test-XXXXXX").string();
    if (!::mkdtemp(pattern.data())) std::abort();
    mPath = pattern;
}

TempDir::~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(mPath, ec);
}

CommandResult runCli(const std::string& args) {
    return runCommand(std::string(VDBHATCH_CLI) + " " + args);
}

CommandResult runCommand(const std::string& command) {
    CommandResult r;
    const std::string cmd = command + " 2>&1";
    FILE* pipe = ::popen(cmd.c_str(), "r");
    if (!pipe) return r;
    std::array<char, 4096> buf;
    size_t n;
    while ((n = std::fread(buf.data(), 1, buf.size(), pipe)) > 0) r.output.append(buf.data(), n);
    const int status = ::pclose(pipe);
    r.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    return r;
}

const TorusScene& torusScene() {
    static TempDir dir;
    static const TorusScene scene = [] {
        TorusScene s{dir.file("torus.vdb"), dir.file("torus.strokes")};
        EXPECT_EQ(runCli("make torus --half-width 5 -o " + s.volume).exitCode, 0);
        EXPECT_EQ(runCli("hatch " + s.volume + " --iso 0 --quiet -o " + s.strokes).exitCode, 0);
        return s;
    }();
    return scene;
}

namespace {

/// The torus of `make torus --half-width 5`, centred at @a x along the x axis.
openvdb::FloatGrid::Ptr sceneTorus(double x) {
    Shape torus = Shape::parse("torus");
    torus.center = openvdb::Vec3d(x, 0.0, 0.0);
    ShapeGridOptions g;
    g.halfWidth = 5.0;
    return makeLevelSet(torus, g);
}

void writeGrid(const std::string& path, const openvdb::FloatGrid::Ptr& grid) {
    openvdb::io::File file(path);
    file.write(openvdb::GridPtrVec{grid});
    file.close();
}

}  // namespace

void writeTorusWithActiveTiles(const std::string& path) {
    const openvdb::FloatGrid::Ptr grid = sceneTorus(0.0);
    const float outside = grid->background();
    grid->tree().addTile(3, openvdb::Coord(4096, 0, 0), -outside, true);
    grid->tree().addTile(2, openvdb::Coord(0, 0, 256), outside, true);
    writeGrid(path, grid);
}

void writeTwoToriApart(const std::string& path, int apart) {
    const openvdb::FloatGrid::Ptr grid = sceneTorus(0.0);
    grid->tree().merge(sceneTorus(double(apart))->tree());
    writeGrid(path, grid);
}

bool fileExists(const std::string& path) { return std::filesystem::exists(path); }

std::vector<KernelSpec> allKernels() {
    std::vector<KernelSpec> k;
    for (const char* name :
         {"central", "bspline", "bspline-qi", "catmull-rom", "gauss:0.8", "gauss:1.5"}) {
        k.push_back(KernelSpec::parse(name));
    }
    return k;
}

openvdb::FloatGrid::Ptr noisyBallScan(int size, const openvdb::Vec3d& centre) {
    auto grid = openvdb::FloatGrid::create(0.0f);
    auto acc = grid->getAccessor();
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> noise(-4.f, 4.f);
    const openvdb::CoordBBox box(openvdb::Coord(0), openvdb::Coord(size - 1));
    for (auto it = box.begin(); it; ++it) {
        const double r = ((*it).asVec3d() - centre).length();
        acc.setValue(*it, float(std::clamp(120.0 - 5.0 * r, 10.0, 110.0)) + noise(rng));
    }
    return grid;
}

std::string readBytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

std::vector<std::string> listDir(const std::string& dir) {
    std::vector<std::string> out;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
        out.push_back(e.path().filename().string());
    }
    std::sort(out.begin(), out.end());
    return out;
}

void writeFile(const std::string& path, const std::string& bytes) {
    std::ofstream out(path, std::ios::binary);
    out << bytes;
}

}  // namespace vdbhatch::test
