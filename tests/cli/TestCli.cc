// The `vdb_hatch` program as a user runs it: exit codes for each kind of failure, what each
// subcommand prints and writes, and that failures leave no output or temporary file behind.
#include <gtest/gtest.h>
#include <vdbhatch/Version.h>
#include <vdbhatch/geometry/Shapes.h>
#include <vdbhatch/io/Npy.h>
#include <vdbhatch/io/Nrrd.h>
#include <vdbhatch/io/VolumeFile.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "TestUtil.h"

namespace vdbhatch {
namespace {

namespace fs = std::filesystem;
using test::listDir;
using test::readBytes;
using test::runCli;

/// @a s quoted for the shell.
std::string q(const std::string& s) {
    std::string out = "'";
    for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return out + "'";
}

std::vector<std::string> lines(const std::string& text) {
    std::vector<std::string> out;
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) out.push_back(line);
    return out;
}

std::vector<std::string> split(const std::string& row, char sep) {
    std::vector<std::string> out;
    std::string field;
    std::istringstream in(row);
    while (std::getline(in, field, sep)) out.push_back(field);
    return out;
}

/// Names in @a dir that start with '.': the temporaries of AtomicFile and TemporaryPath.
std::vector<std::string> hiddenFiles(const std::string& dir) {
    std::vector<std::string> out;
    for (const std::string& n : listDir(dir)) {
        if (!n.empty() && n[0] == '.') out.push_back(n);
    }
    return out;
}

const char* const kCsvHeader = "x,y,z,value,gx,gy,gz,k1,k2,e1x,e1y,e1z,e2x,e2y,e2z,flags";

class TestCli : public ::testing::Test {
protected:
    void SetUp() override { initialize(); }

    /// A small density NRRD (4 x 3 x 2, spacing 1 0.5 2) in the temp dir.
    std::string smallNrrd(const std::string& name = "in.nrrd") {
        DenseVolume d;
        d.dims = {4, 3, 2};
        d.spacing = {1.0, 0.5, 2.0};
        for (std::size_t i = 0; i < d.voxelCount(); ++i) d.values.push_back(float(i % 5) * 10.f);
        const std::string path = mDir.file(name);
        writeNrrd(path, d);
        return path;
    }

    /// The level-set sphere of `make sphere` (radius 20 voxels, spacing 1, centre 0), made
    /// in this process to keep the tests quick.
    std::string sphereVdb() {
        const std::string path = mDir.file("sphere.vdb");
        writeVdb(path, makeLevelSet(Shape::parse("sphere")));
        return path;
    }

    std::string writePoints(const std::string& text, const std::string& name = "points.txt") {
        const std::string path = mDir.file(name);
        test::writeFile(path, text);
        return path;
    }

    void expectNoTemporaries() {
        for (const std::string& name : hiddenFiles(mDir.path())) ADD_FAILURE() << "left: " << name;
    }

    test::TempDir mDir;
};

TEST_F(TestCli, HelpExitsZeroAndNamesTheSubcommands) {
    const auto r = runCli("--help");
    EXPECT_EQ(r.exitCode, 0) << r.output;
    for (const char* sub : {"info", "import", "make", "probe"}) {
        EXPECT_NE(r.output.find(sub), std::string::npos) << sub << "\n" << r.output;
    }
    // One version: the CMake project's, which the stroke header records too.
    const auto version = runCli("--version");
    EXPECT_EQ(version.exitCode, 0);
    EXPECT_NE(version.output.find(std::string("vdb_hatch ") + kVersion), std::string::npos)
        << version.output;
    const auto probe = runCli("probe --help");
    EXPECT_EQ(probe.exitCode, 0) << probe.output;
    EXPECT_NE(probe.output.find(kCsvHeader), std::string::npos) << probe.output;
}

TEST_F(TestCli, UnknownSubcommandOrFlagExitsTwo) {
    const std::string nrrd = smallNrrd();
    EXPECT_EQ(runCli("").exitCode, 2);
    EXPECT_EQ(runCli("frobnicate").exitCode, 2);
    EXPECT_EQ(runCli("--bogus info " + q(nrrd)).exitCode, 2);
    EXPECT_EQ(runCli("info --bogus " + q(nrrd)).exitCode, 2);
}

TEST_F(TestCli, MissingOrMalformedArgumentsExitTwo) {
    const std::string nrrd = smallNrrd();
    EXPECT_EQ(runCli("info").exitCode, 2);               // VOLUME is required
    EXPECT_EQ(runCli("import " + q(nrrd)).exitCode, 2);  // -o is required
    EXPECT_EQ(runCli("info " + q(nrrd) + " --dims 3 3").exitCode, 2);
    EXPECT_EQ(runCli("info " + q(nrrd) + " --spacing 1 1 1").exitCode, 2);
    EXPECT_EQ(runCli("info " + q(nrrd) + " --polarity inside").exitCode, 2);
}

TEST_F(TestCli, MakeUsageErrorsExitTwoAndWriteNothing) {
    EXPECT_EQ(runCli("make cube -o " + q(mDir.file("c.vdb"))).exitCode, 2);
    EXPECT_EQ(runCli("make sphere --form fog -o " + q(mDir.file("c.vdb"))).exitCode, 2);
    EXPECT_EQ(runCli("make sphere --radius 4 -o " + q(mDir.file("c.png"))).exitCode, 2);
    EXPECT_TRUE(listDir(mDir.path()).empty());
}

TEST_F(TestCli, InfoListsTheGridsOfEverySharedVdb) {
    if (test::sharedDataDir().empty()) GTEST_SKIP() << "no shared data folder";
    // From shared/data/README.md; the zeno grids have no name.
    const std::vector<std::pair<std::string, std::string>> files = {
        {"openvdb_cube.vdb", "'ls_cube'"}, {"openvdb_icosahedron.vdb", "'ls_icosahedron'"},
        {"zeno_sphere.vdb", "[0] ''"},     {"zeno_res.vdb", "[0] ''"},
        {"elyg_pig.vdb", "'density'"},     {"elyg_pyro.vdb", "'density'"},
        {"elyg_test.vdb", "'density'"},    {"elyg_fogTommy.vdb", "'density'"},
        {"zeno_vel_bound.vdb", "'vel'"},
    };
    for (const auto& [name, grid] : files) {
        const std::string path = test::sharedDataDir() + "/vdb/" + name;
        if (!test::fileExists(path)) continue;
        const auto r = runCli("info " + q(path));
        EXPECT_EQ(r.exitCode, 0) << name << "\n" << r.output;
        EXPECT_NE(r.output.find(grid), std::string::npos) << name << "\n" << r.output;
        EXPECT_NE(r.output.find("1 grid"), std::string::npos) << name << "\n" << r.output;
    }
}

TEST_F(TestCli, InfoOnTheVelocityFieldSaysItIsNotScalar) {
    if (test::sharedDataDir().empty()) GTEST_SKIP() << "no shared data folder";
    const auto r = runCli("info " + q(test::sharedDataDir() + "/vdb/zeno_vel_bound.vdb"));
    EXPECT_EQ(r.exitCode, 0) << r.output;
    EXPECT_NE(r.output.find("vec3s"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("not scalar"), std::string::npos) << r.output;
}

TEST_F(TestCli, ImportOfTheVelocityFieldExitsThreeWithoutOutput) {
    if (test::sharedDataDir().empty()) GTEST_SKIP() << "no shared data folder";
    const std::string out = mDir.file("vel.vdb");
    const auto r =
        runCli("import " + q(test::sharedDataDir() + "/vdb/zeno_vel_bound.vdb") + " -o " + q(out));
    EXPECT_EQ(r.exitCode, 3) << r.output;
    EXPECT_NE(r.output.find("vec3s"), std::string::npos) << r.output;
    EXPECT_TRUE(listDir(mDir.path()).empty());
}

TEST_F(TestCli, InfoDescribesANrrd) {
    const auto r = runCli("info " + q(smallNrrd()));
    EXPECT_EQ(r.exitCode, 0) << r.output;
    EXPECT_NE(r.output.find("polarity: density"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("voxel size: 1 0.5 2"), std::string::npos) << r.output;
}

TEST_F(TestCli, InfoOnMissingOrBadFilesExitsThree) {
    EXPECT_EQ(runCli("info " + q(mDir.file("absent.vdb"))).exitCode, 3);
    EXPECT_EQ(runCli("info " + q(mDir.file("absent.nrrd"))).exitCode, 3);
    test::writeFile(mDir.file("bad.nrrd"), "NRRD0004\ntype: uchar\n\n");
    const auto r = runCli("info " + q(mDir.file("bad.nrrd")));
    EXPECT_EQ(r.exitCode, 3) << r.output;
    EXPECT_NE(r.output.find(mDir.file("bad.nrrd")), std::string::npos) << r.output;
}

TEST_F(TestCli, ImportWritesAVdbThatLoads) {
    const std::string in = smallNrrd();
    const std::string out = mDir.file("out.vdb");
    const auto r = runCli("import " + q(in) + " -o " + q(out));
    ASSERT_EQ(r.exitCode, 0) << r.output;
    const Volume v = loadVolume(out);
    EXPECT_EQ(v.name, "density");
    EXPECT_EQ(v.polarity, Polarity::Density);
    EXPECT_DOUBLE_EQ(v.grid->voxelSize()[1], 0.5);
    const DenseVolume d = readNrrd(in);
    auto acc = v.grid->getConstAccessor();
    for (std::size_t k = 0; k < d.dims[2]; ++k)
        for (std::size_t j = 0; j < d.dims[1]; ++j)
            for (std::size_t i = 0; i < d.dims[0]; ++i) {
                EXPECT_EQ(acc.getValue(openvdb::Coord(int(i), int(j), int(k))), d.at(i, j, k));
            }
    EXPECT_EQ(listDir(mDir.path()), (std::vector<std::string>{"in.nrrd", "out.vdb"}));

    const auto named = runCli("import " + q(in) + " -o " + q(out) + " --name ct");
    ASSERT_EQ(named.exitCode, 0) << named.output;
    EXPECT_EQ(loadVolume(out).name, "ct");
}

TEST_F(TestCli, ImportIntoMissingDirectoryExitsFourAndCreatesNothing) {
    const std::string in = smallNrrd();
    const auto r = runCli("import " + q(in) + " -o " + q(mDir.file("missing/out.vdb")));
    EXPECT_EQ(r.exitCode, 4) << r.output;
    EXPECT_FALSE(fs::exists(mDir.file("missing")));
    EXPECT_EQ(listDir(mDir.path()), std::vector<std::string>{"in.nrrd"});

    fs::create_directory(mDir.file("adir"));
    EXPECT_EQ(runCli("import " + q(in) + " -o " + q(mDir.file("adir"))).exitCode, 4);
    EXPECT_TRUE(listDir(mDir.file("adir")).empty());
    expectNoTemporaries();
}

TEST_F(TestCli, ImportOntoItsInputExitsTwoAndLeavesItIntact) {
    const std::string in = smallNrrd();
    const std::string before = readBytes(in);
    for (const std::string& out : {in, mDir.path() + "/./in.nrrd"}) {
        const auto r = runCli("import " + q(in) + " -o " + q(out));
        EXPECT_EQ(r.exitCode, 2) << r.output;
        EXPECT_NE(r.output.find("input"), std::string::npos) << r.output;
    }
    EXPECT_EQ(readBytes(in), before);
    EXPECT_EQ(listDir(mDir.path()), std::vector<std::string>{"in.nrrd"});
}

TEST_F(TestCli, RawImport) {
    const std::string raw = mDir.file("v.raw");
    test::writeFile(raw, std::string("\x00\x01\x00\x02\x00\x03\x00\x04", 8));
    const std::string out = mDir.file("v.vdb");
    const auto r = runCli("import " + q(raw) +
                          " --dims 2 2 1 --type uint16 --endian big "
                          "--spacing 1 2 3 -o " +
                          q(out));
    ASSERT_EQ(r.exitCode, 0) << r.output;
    const Volume v = loadVolume(out);
    EXPECT_EQ(v.grid->tree().getValue(openvdb::Coord(1, 1, 0)), 4.0f);
    EXPECT_DOUBLE_EQ(v.grid->voxelSize()[2], 3.0);
}

TEST_F(TestCli, RawImportWithWrongDimsExitsThreeWithoutOutput) {
    const std::string raw = mDir.file("v.raw");
    test::writeFile(raw, std::string(8, '\x05'));
    const std::string out = mDir.file("v.vdb");
    for (const char* dims : {"3 3 3", "2 2 1", "1 1 1"}) {
        const auto r = runCli("import " + q(raw) + " --dims " + dims + " -o " + q(out));
        EXPECT_EQ(r.exitCode, 3) << dims << "\n" << r.output;
        EXPECT_NE(r.output.find(raw), std::string::npos) << r.output;
    }
    EXPECT_EQ(runCli("import " + q(raw) + " --dims 2 2 2 --type int64 -o " + q(out)).exitCode, 2);
    EXPECT_EQ(runCli("import " + q(raw) + " --dims 2 2 2 --endian pdp -o " + q(out)).exitCode, 2);
    // Sizes are unsigned: -32 was read as 18446744073709551584 (issue 18, row 16).
    const auto negative = runCli("import " + q(raw) + " --dims 2 -32 2 -o " + q(out));
    EXPECT_EQ(negative.exitCode, 2) << negative.output;
    EXPECT_EQ(negative.output.find("18446744073709551584"), std::string::npos) << negative.output;
    EXPECT_EQ(listDir(mDir.path()), std::vector<std::string>{"v.raw"});
}

TEST_F(TestCli, MakeTorusVdb) {
    const std::string out = mDir.file("t.vdb");
    const auto r = runCli("make torus -o " + q(out));
    ASSERT_EQ(r.exitCode, 0) << r.output;
    const Volume v = loadVolume(out);
    EXPECT_EQ(v.polarity, Polarity::LevelSet);
    EXPECT_GT(v.grid->activeVoxelCount(), 0u);
    auto acc = v.grid->getConstAccessor();
    // Default torus: R 30, r 12, axis z, centre 0: inside on the tube's core circle,
    // outside at the centre hole.
    EXPECT_LT(acc.getValue(openvdb::Coord(30, 0, 0)), 0.0f);
    EXPECT_GT(acc.getValue(openvdb::Coord(0, 0, 0)), 0.0f);
    EXPECT_EQ(listDir(mDir.path()), std::vector<std::string>{"t.vdb"});
}

TEST_F(TestCli, MakeSphereDensity8Nrrd) {
    const std::string out = mDir.file("s.nrrd");
    const auto r = runCli("make sphere --form density8 -o " + q(out));
    ASSERT_EQ(r.exitCode, 0) << r.output;
    const DenseVolume d = readNrrd(out);
    float hi = 0.0f;
    for (float v : d.values) {
        ASSERT_GE(v, 0.0f);
        ASSERT_LE(v, 255.0f);
        ASSERT_EQ(v, std::round(v));
        hi = std::max(hi, v);
    }
    EXPECT_GT(hi, 127.5f);
    const Volume v = loadVolume(out);
    EXPECT_EQ(v.polarity, Polarity::Density);
    // Centre inside (high), a corner of the box outside (low).
    const auto inside = v.grid->transform().worldToIndexNodeCentered(openvdb::Vec3d(0.0));
    EXPECT_GT(v.grid->getConstAccessor().getValue(inside), 127.5f);
    EXPECT_LT(d.values.front(), 127.5f);
}

TEST_F(TestCli, ProbeWritesOneCsvRowPerPointInOrder) {
    const std::string sphere = sphereVdb();
    const std::vector<openvdb::Vec3d> points = {
        {20, 0, 0}, {0, 20, 0}, {0, 0, -20}, {-14.142135623730951, 14.142135623730951, 0}};
    const std::string file = writePoints(
        "# points on the sphere of radius 20\n20 0 0\n\n"
        "  0 20 0   # a comment\n0\t0\t-20\n"
        "-14.142135623730951 14.142135623730951 0\n");
    const std::string csv = mDir.file("out.csv");
    const auto r = runCli("probe " + q(sphere) + " --points " + q(file) + " -o " + q(csv));
    ASSERT_EQ(r.exitCode, 0) << r.output;
    const auto rows = lines(readBytes(csv));
    ASSERT_EQ(rows.size(), points.size() + 1);
    EXPECT_EQ(rows[0], kCsvHeader);
    for (std::size_t i = 0; i < points.size(); ++i) {
        const auto f = split(rows[i + 1], ',');
        ASSERT_EQ(f.size(), 16u) << rows[i + 1];
        for (int a = 0; a < 3; ++a) EXPECT_EQ(std::stod(f[a]), points[i][a]) << rows[i + 1];
        // On the surface, |gradient| ~ 1 and k1 ~ k2 ~ 1/20 (convex: positive).
        EXPECT_NEAR(std::stod(f[3]), 0.0, 0.1) << rows[i + 1];
        EXPECT_NEAR(std::stod(f[7]), 0.05, 0.005) << rows[i + 1];
        EXPECT_NEAR(std::stod(f[8]), 0.05, 0.005) << rows[i + 1];
        EXPECT_EQ(f[15].find_first_not_of("0123456789"), std::string::npos) << rows[i + 1];
    }
    expectNoTemporaries();

    // The same to stdout, followed by the log line on stderr (runCli merges the two).
    const auto s = runCli("probe " + q(sphere) + " --points " + q(file));
    ASSERT_EQ(s.exitCode, 0) << s.output;
    const std::string table = readBytes(csv);
    EXPECT_EQ(s.output.substr(0, table.size()), table);
    EXPECT_EQ(s.output.substr(table.size()), "probed 4 points with kernel bspline\n");
}

TEST_F(TestCli, ProbeWithBadPointsExitsThree) {
    const std::string sphere = sphereVdb();
    const std::string csv = mDir.file("out.csv");
    const std::vector<std::pair<std::string, std::string>> bad = {
        {"1 2 3\n4 5\n", ":2:"},
        {"1 two 3\n", "'two'"},
        {"1 2 3 4\n", ":1:"},
        {"1,2,3\n", ":1:"},
    };
    for (const auto& [text, where] : bad) {
        const std::string file = writePoints(text);
        const auto r = runCli("probe " + q(sphere) + " --points " + q(file) + " -o " + q(csv));
        EXPECT_EQ(r.exitCode, 3) << text << "\n" << r.output;
        EXPECT_NE(r.output.find(file), std::string::npos) << r.output;
        EXPECT_NE(r.output.find(where), std::string::npos) << r.output;
    }
    EXPECT_EQ(listDir(mDir.path()), (std::vector<std::string>{"points.txt", "sphere.vdb"}));
}

TEST_F(TestCli, ProbeWithNonFiniteOrMissingPointsExitsThree) {
    const std::string sphere = sphereVdb();
    const std::string csv = mDir.file("out.csv");
    const std::string file = writePoints("0 0 0\nnan 0 0\n");
    const auto r = runCli("probe " + q(sphere) + " --points " + q(file) + " -o " + q(csv));
    EXPECT_EQ(r.exitCode, 3) << r.output;
    EXPECT_NE(r.output.find(file + ":2:"), std::string::npos) << r.output;
    const std::string none = mDir.file("none.txt");
    const auto missing = runCli("probe " + q(sphere) + " --points " + q(none) + " -o " + q(csv));
    EXPECT_EQ(missing.exitCode, 3) << missing.output;
    EXPECT_NE(missing.output.find(none), std::string::npos) << missing.output;
    EXPECT_EQ(listDir(mDir.path()), (std::vector<std::string>{"points.txt", "sphere.vdb"}));
}

TEST_F(TestCli, ProbeWithUnknownKernelExitsTwo) {
    const std::string sphere = sphereVdb();
    const std::string file = writePoints("20 0 0\n");
    const std::string csv = mDir.file("out.csv");
    for (const char* kernel : {"cubic", "gauss:", "gauss:0.1"}) {
        const auto r = runCli("probe " + q(sphere) + " --points " + q(file) + " --kernel " +
                              kernel + " -o " + q(csv));
        EXPECT_EQ(r.exitCode, 2) << kernel << "\n" << r.output;
        EXPECT_NE(r.output.find("kernel"), std::string::npos) << r.output;
    }
    EXPECT_EQ(runCli("probe " + q(sphere) + " -o " + q(csv)).exitCode, 2);  // --points required
    EXPECT_EQ(listDir(mDir.path()), (std::vector<std::string>{"points.txt", "sphere.vdb"}));
}

TEST_F(TestCli, ProbeWithNamedKernels) {
    const std::string sphere = sphereVdb();
    const std::string file = writePoints("20 0 0\n");
    for (const char* kernel : {"central", "catmull-rom", "gauss:1.5"}) {
        const auto r =
            runCli("probe " + q(sphere) + " --points " + q(file) + " --kernel " + kernel);
        EXPECT_EQ(r.exitCode, 0) << kernel << "\n" << r.output;
        EXPECT_NE(r.output.find(std::string("with kernel ") + kernel), std::string::npos)
            << r.output;
    }
}

TEST_F(TestCli, ProbeReadsPointsFromStdin) {
    const std::string sphere = sphereVdb();
    const std::string file = writePoints("0 0 20\n-20 0 0\n");
    const auto r = runCli("probe " + q(sphere) + " --points - < " + q(file));
    ASSERT_EQ(r.exitCode, 0) << r.output;
    const auto rows = lines(r.output);
    ASSERT_EQ(rows.size(), 4u) << r.output;  // header, two points, the log line
    EXPECT_EQ(rows[0], kCsvHeader);
    EXPECT_EQ(rows[1].rfind("0,0,20,", 0), 0u) << rows[1];
    EXPECT_EQ(rows[2].rfind("-20,0,0,", 0), 0u) << rows[2];

    const std::string bad = writePoints("1 2 3\n4 5\n", "bad.txt");
    const auto b = runCli("probe " + q(sphere) + " --points - < " + q(bad));
    EXPECT_EQ(b.exitCode, 3) << b.output;
    EXPECT_NE(b.output.find("stdin:2:"), std::string::npos) << b.output;
}

// Issue 16, item 7: binary points in (NRRD 3 x N as teem-gprobe's -pi, .npy N x 3) and
// binary tables out, holding exactly what the CSV holds.
TEST_F(TestCli, ProbeReadsAndWritesBinaryTablesWithTheCsvValues) {
    const std::string sphere = sphereVdb();
    const std::vector<double> xyz = {20, 0, 0, 0, 0.1, 20.2, -14.142135623730951, 1.0 / 3.0, 3};
    const std::string text = writePoints(
        "20 0 0\n0 0.1 20.2\n-14.142135623730951 "
        "0.3333333333333333 3\n");
    const std::string nrrdPoints = writePoints(
        "NRRD0004\ntype: double\ndimension: 2\nsizes: 3 3\nendian: big\n"
        "encoding: raw\n\n" +
            test::encode(xyz, Endian::Big),
        "points.nrrd");
    std::ostringstream npy;
    writeNpyTable(npy, 3, 3, xyz.data());
    const std::string npyPoints = writePoints(npy.str(), "points.npy");

    const std::string csv = mDir.file("out.csv");
    ASSERT_EQ(runCli("probe " + q(sphere) + " --points " + q(text) + " -o " + q(csv)).exitCode, 0);
    const std::string expected = readBytes(csv);
    std::vector<double> values;
    for (const std::string& row : lines(expected)) {
        if (row == kCsvHeader) continue;
        for (const std::string& f : split(row, ',')) values.push_back(std::stod(f));
    }
    ASSERT_EQ(values.size(), 3u * 16u);

    for (const std::string& points : {nrrdPoints, npyPoints}) {
        const auto r = runCli("probe " + q(sphere) + " --points " + q(points) + " -o " + q(csv));
        ASSERT_EQ(r.exitCode, 0) << r.output;
        EXPECT_EQ(readBytes(csv), expected) << points;
    }
    const std::string nrrd = mDir.file("out.nrrd"), npyOut = mDir.file("out.npy");
    ASSERT_EQ(runCli("probe " + q(sphere) + " --points " + q(text) + " -o " + q(nrrd)).exitCode, 0);
    ASSERT_EQ(runCli("probe " + q(sphere) + " --points " + q(text) + " -o " + q(npyOut)).exitCode,
              0);
    const NrrdArray table = readNrrdArray(nrrd);
    EXPECT_EQ(table.sizes, (std::vector<std::size_t>{16, 3}));
    EXPECT_EQ(table.values, values);
    EXPECT_TRUE(test::contains(readBytes(nrrd), std::string("columns:=") + kCsvHeader + "\n"));
    const NpyArray array = readNpy(npyOut);
    EXPECT_EQ(array.shape, (std::vector<std::size_t>{3, 16}));
    EXPECT_EQ(array.values, values);
    expectNoTemporaries();
}

TEST_F(TestCli, ProbeRefusesBadBinaryPointsAndEmptyNrrdTables) {
    const std::string sphere = sphereVdb();
    const std::string out = mDir.file("out.nrrd");
    const std::string wide = writePoints(
        "NRRD0004\ntype: float\ndimension: 2\nsizes: 4 1\nendian: little\nencoding: raw\n\n" +
            test::encode(std::vector<float>(4, 1.0f), Endian::Little),
        "wide.nrrd");
    auto r = runCli("probe " + q(sphere) + " --points " + q(wide) + " -o " + q(out));
    EXPECT_EQ(r.exitCode, 3) << r.output;
    EXPECT_TRUE(test::contains(r.output, wide + ": NRRD points must be 3 x N")) << r.output;
    const std::string empty = writePoints("# no points\n", "empty.txt");
    r = runCli("probe " + q(sphere) + " --points " + q(empty) + " -o " + q(out));
    EXPECT_EQ(r.exitCode, 3) << r.output;
    EXPECT_TRUE(test::contains(r.output, "cannot be empty")) << r.output;
    // No points is still a table for CSV and .npy.
    const std::string npyOut = mDir.file("none.npy");
    r = runCli("probe " + q(sphere) + " --points " + q(empty) + " -o " + q(npyOut));
    ASSERT_EQ(r.exitCode, 0) << r.output;
    EXPECT_EQ(readNpy(npyOut).shape, (std::vector<std::size_t>{0, 16}));
    EXPECT_FALSE(test::fileExists(out));
}

TEST_F(TestCli, ProbeOutputFailuresLeaveNothing) {
    const std::string sphere = sphereVdb();
    const std::string file = writePoints("20 0 0\n");
    const std::string before = readBytes(sphere);
    const auto missingDir = runCli("probe " + q(sphere) + " --points " + q(file) + " -o " +
                                   q(mDir.file("missing/out.csv")));
    EXPECT_EQ(missingDir.exitCode, 4) << missingDir.output;
    const auto ontoInput =
        runCli("probe " + q(sphere) + " --points " + q(file) + " -o " + q(sphere));
    EXPECT_EQ(ontoInput.exitCode, 2) << ontoInput.output;
    EXPECT_EQ(readBytes(sphere), before);
    // Issue 18, row 5: nor onto the points, however spelled.
    const auto ontoPoints = runCli("probe " + q(sphere) + " --points " + q(file) + " -o " +
                                   q(mDir.path() + "/./points.txt"));
    EXPECT_EQ(ontoPoints.exitCode, 2) << ontoPoints.output;
    EXPECT_TRUE(test::contains(ontoPoints.output, "--points")) << ontoPoints.output;
    EXPECT_EQ(readBytes(file), "20 0 0\n");
    EXPECT_EQ(listDir(mDir.path()), (std::vector<std::string>{"points.txt", "sphere.vdb"}));
}

TEST_F(TestCli, StatsPrintsLevelsAsTextAndJson) {
    const std::string in = sphereVdb();
    const auto text = runCli("stats " + q(in) + " --kernel bspline");
    ASSERT_EQ(text.exitCode, 0) << text.output;
    EXPECT_NE(text.output.find("cells/region"), std::string::npos) << text.output;
    const auto json = runCli("stats " + q(in) + " --json");
    ASSERT_EQ(json.exitCode, 0) << json.output;
    for (const char* key : {"\"levels\"", "\"build_seconds\"", "\"memory_bytes\"",
                            "\"value_range\"", "\"max_gradient\"", "\"max_mean_curvature\""}) {
        EXPECT_NE(json.output.find(key), std::string::npos) << key << "\n" << json.output;
    }
}

TEST_F(TestCli, StatsKeepsAMemoryLimitOrRefusesIt) {
    // Issue 15, item 1: --memory-limit on stats. Too small: exit 3, a message naming it, no
    // statistics; large enough: the same statistics as without, the limit and peak reported.
    const std::string in = sphereVdb();
    for (const char* limit : {"1M", "40M"}) {
        const auto small = runCli("stats " + q(in) + " --json --memory-limit " + limit);
        EXPECT_EQ(small.exitCode, 3) << limit << ": " << small.output;
        EXPECT_TRUE(
            test::contains(small.output, std::string("--memory-limit ") + limit + " is too small"))
            << small.output;
        EXPECT_FALSE(test::contains(small.output, "\"levels\"")) << small.output;
    }
    EXPECT_EQ(runCli("stats " + q(in) + " --memory-limit lots").exitCode, 2);
    const auto limited = runCli("stats " + q(in) + " --json --memory-limit 8G");
    const auto free = runCli("stats " + q(in) + " --json");
    ASSERT_EQ(limited.exitCode, 0) << limited.output;
    ASSERT_EQ(free.exitCode, 0) << free.output;
    // The JSON line of the output (progress, if any, goes before it on stderr).
    auto parse = [](const std::string& output) {
        return nlohmann::json::parse(output.substr(output.find('{')));
    };
    auto statistics = [&](const std::string& output) {
        nlohmann::json j = parse(output);
        for (const char* key : {"build_seconds", "peak_bytes", "memory_limit"}) {
            EXPECT_TRUE(j.contains(key)) << key;
            j.erase(key);
        }
        return j.dump();
    };
    EXPECT_EQ(statistics(limited.output), statistics(free.output));
    const nlohmann::json j = parse(limited.output);
    EXPECT_EQ(j["memory_limit"].get<std::size_t>(), std::size_t(8) << 30);
    EXPECT_LT(j["peak_bytes"].get<std::size_t>(), std::size_t(8) << 30);
}

TEST_F(TestCli, SeedKeepsAMemoryLimitOrRefusesIt) {
    // seed builds the statistics hierarchy as stats and hatch do, under the same limit.
    const std::string in = sphereVdb();
    const auto small = runCli("seed " + q(in) + " --iso 0 --memory-limit 1M");
    EXPECT_EQ(small.exitCode, 3) << small.output;
    EXPECT_TRUE(test::contains(small.output, "--memory-limit 1M is too small")) << small.output;
    const std::string limited = mDir.file("limited.csv"), free = mDir.file("free.csv");
    ASSERT_EQ(runCli("seed " + q(in) + " --iso 0 --memory-limit 8G -o " + q(limited)).exitCode, 0);
    ASSERT_EQ(runCli("seed " + q(in) + " --iso 0 -o " + q(free)).exitCode, 0);
    EXPECT_EQ(test::readBytes(limited), test::readBytes(free));
    EXPECT_FALSE(test::readBytes(free).empty());
}

TEST_F(TestCli, StatsWithBadInputOrKernelFails) {
    EXPECT_EQ(runCli("stats " + q(mDir.file("missing.vdb"))).exitCode, 3);
    EXPECT_EQ(runCli("stats " + q(sphereVdb()) + " --kernel nope").exitCode, 2);
}

}  // namespace
}  // namespace vdbhatch
