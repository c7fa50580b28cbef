// `vdb_hatch hatch` and `vdb_hatch export` as a user runs them.
#include <gtest/gtest.h>
#include <vdbhatch/trace/StrokeFile.h>
#include <vdbhatch/util/Json.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "TestUtil.h"

namespace vdbhatch {
namespace {

using test::contains;
using test::fileExists;
using test::listDir;
using test::readBytes;
using test::runCli;

class HatchCli : public ::testing::Test {
protected:
    const std::string torus = test::torusScene().volume;
};

TEST_F(HatchCli, WritesStrokesReportAndSummary) {
    test::TempDir out;
    const auto r = runCli("hatch " + torus + " --iso 0 -o " + out.file("t.strokes") + " --report " +
                          out.file("r.json"));
    ASSERT_EQ(r.exitCode, 0) << r.output;
    EXPECT_TRUE(contains(r.output, "strokes ("));
    EXPECT_TRUE(contains(r.output, "segments per stroke"));
    EXPECT_TRUE(contains(r.output, "tracing"));
    const StrokeSet set = readStrokeFile(out.file("t.strokes"));
    EXPECT_GT(set.strokes.size(), 1000u);
    const std::string report = readBytes(out.file("r.json"));
    for (const char* key : {"\"strokes\"", "\"cross_hatches\"", "\"points\"", "\"bytes\"",
                            "\"mean_segments_per_stroke\"", "\"hierarchy\"", "\"tracing\"",
                            "\"write\"", "\"stops\""}) {
        EXPECT_TRUE(contains(report, key)) << key;
    }
    EXPECT_TRUE(contains(report, "\"strokes\": " + std::to_string(set.strokes.size())));
}

TEST_F(HatchCli, SameFileForAnyThreadCount) {
    test::TempDir out;
    ASSERT_EQ(runCli("hatch " + torus + " --iso 0 --quiet --threads 1 -o " + out.file("1.strokes"))
                  .exitCode,
              0);
    ASSERT_EQ(runCli("hatch " + torus + " --iso 0 --quiet --threads 2 -o " + out.file("2.strokes"))
                  .exitCode,
              0);
    ASSERT_EQ(runCli("hatch " + torus + " --iso 0 --quiet -o " + out.file("n.strokes")).exitCode,
              0);
    EXPECT_EQ(readBytes(out.file("1.strokes")), readBytes(out.file("2.strokes")));
    EXPECT_EQ(readBytes(out.file("1.strokes")), readBytes(out.file("n.strokes")));
}

TEST_F(HatchCli, SameFileForAnyMemoryLimitAndThePeakStaysUnderIt) {
    // Issue 15: a limit the run fits in gives the same bytes, with the peak under it; one it
    // cannot fit in is refused with exit 3 and no output; a size that is no size is exit 2.
    test::TempDir out;
    ASSERT_EQ(runCli("hatch " + torus + " --iso 0 --quiet -o " + out.file("free.strokes")).exitCode,
              0);
    const std::string expected = readBytes(out.file("free.strokes"));
    int fitted = 0, refused = 0;
    for (const int mib : {8, 96, 128, 160, 256, 512, 2048}) {
        const std::string name = std::to_string(mib) + "M";
        const std::string strokes = out.file(name + ".strokes"), json = out.file(name + ".json");
        const auto r = runCli("hatch " + torus + " --iso 0 --quiet --memory-limit " + name +
                              " -o " + strokes + " --report " + json);
        if (r.exitCode == 3) {
            EXPECT_TRUE(contains(r.output, "--memory-limit " + name + " is too small")) << r.output;
            EXPECT_FALSE(test::fileExists(strokes));
            ++refused;
            continue;
        }
        ASSERT_EQ(r.exitCode, 0) << r.output;
        ++fitted;
        EXPECT_EQ(readBytes(strokes), expected) << name;
        const Json report = Json::parse(readBytes(json));
        EXPECT_EQ(report.at("memory_limit").get<std::size_t>(), std::size_t(mib) << 20);
        // AddressSanitizer's quarantine and shadow memory are not the program's to budget.
        if (!test::kSanitized) {
            EXPECT_LE(report.at("peak_bytes").get<std::size_t>(), std::size_t(mib) << 20) << name;
        }
    }
    EXPECT_GT(fitted, 0);
    EXPECT_GT(refused, 0);  // 8M holds not even the program
    for (const char* bad : {"lots", "0", "-1G", "1X", "1.5.2M"}) {
        const auto r = runCli("hatch " + torus + " --iso 0 --quiet --memory-limit " +
                              std::string(bad) + " -o " + out.file("bad.strokes"));
        EXPECT_EQ(r.exitCode, 2) << bad << ": " << r.output;
        EXPECT_TRUE(contains(r.output, "memory size")) << r.output;
    }
    EXPECT_FALSE(test::fileExists(out.file("bad.strokes")));
}

TEST_F(HatchCli, DrawKeepsAMemoryLimitOrRefusesIt) {
    // Issue 15, item 1, for draw: a limit the drawing fits in gives the same bytes; one it does
    // not is refused with exit 3, a message and no drawing, whichever stage it stops at (the
    // load, the reconstructed surface, the contours' mesh).
    test::TempDir out;
    const std::string strokes = out.file("t.strokes");
    ASSERT_EQ(runCli("hatch " + torus + " --iso 0 --quiet -o " + strokes).exitCode, 0);
    const std::string draw = "draw " + strokes + " --volume " + torus + " --quiet";
    ASSERT_EQ(runCli(draw + " -o " + out.file("free.svg")).exitCode, 0);
    const std::string expected = readBytes(out.file("free.svg"));
    int fitted = 0, refused = 0;
    for (const int mib : {8, 64, 80, 96, 128, 2048}) {
        const std::string name = std::to_string(mib) + "M", svg = out.file(name + ".svg");
        const auto r = runCli(draw + " --memory-limit " + name + " -o " + svg + " --report " +
                              out.file(name + ".json"));
        if (r.exitCode == 3) {
            EXPECT_TRUE(contains(r.output, "--memory-limit " + name + " is too small")) << r.output;
            EXPECT_FALSE(fileExists(svg));
            EXPECT_FALSE(fileExists(out.file(name + ".json")));
            ++refused;
            continue;
        }
        ASSERT_EQ(r.exitCode, 0) << r.output;
        ++fitted;
        EXPECT_EQ(readBytes(svg), expected) << name;
        const Json report = Json::parse(readBytes(out.file(name + ".json")));
        EXPECT_EQ(report.at("memory_limit").get<std::size_t>(), std::size_t(mib) << 20);
        EXPECT_GT(report.at("peak_bytes").get<std::size_t>(), 0u);
    }
    EXPECT_GT(fitted, 0);
    EXPECT_GT(refused, 0);  // 8M holds not even the program
    EXPECT_EQ(runCli(draw + " --memory-limit lots -o " + out.file("bad.svg")).exitCode, 2);
    EXPECT_FALSE(fileExists(out.file("bad.svg")));
}

TEST_F(HatchCli, NoCrossMeansNoCrossHatches) {
    test::TempDir out;
    ASSERT_EQ(runCli("hatch " + torus + " --iso 0 --quiet --no-cross -o " + out.file("t.strokes"))
                  .exitCode,
              0);
    EXPECT_EQ(readBytes(out.file("t.strokes")).substr(32, 8), std::string(8, '\0'));
}

TEST_F(HatchCli, BadOptionsFailBeforeAnyOutput) {
    test::TempDir out;
    const std::string o = " -o " + out.file("t.strokes");
    for (const char* args : {"--iso abc",
                             "--iso nan",
                             "--iso ''",
                             "--iso 0 --tolerance -1",
                             "--iso 0 --max-length 0",
                             "--iso 0 --max-turn 200",
                             "--iso 0 --kernel cubic",
                             "--iso 0 --light 0 0 0",
                             "--iso 0 --orientation spiral",
                             "--iso 0 --field fast",
                             "--iso 0 --threads -2",
                             "--iso 0 --cross-length 2",
                             "--iso 0 --bogus",
                             "--iso 0 --min-step 3 --max-step 1",
                             "--iso 0 --max-length nan",
                             "--iso 0 --min-relative-anisotropy 2",
                             "--iso 0 --min-step 1e-300",
                             "--iso 0 --tolerance 1e-300",
                             "--iso 0 --seed -1",
                             "--iso 0 --max-strokes -1"}) {
        const auto r = runCli("hatch " + torus + " " + std::string(args) + o);
        EXPECT_EQ(r.exitCode, 2) << args << ": " << r.output;
        EXPECT_TRUE(listDir(out.path()).empty()) << args;
    }
    const auto sameReport =
        runCli("hatch " + torus + " --iso 0" + o + " --report " + out.file("t.strokes"));
    EXPECT_EQ(sameReport.exitCode, 2) << sameReport.output;
    EXPECT_TRUE(listDir(out.path()).empty());
    const auto missing = runCli("hatch " + torus + " --iso 0 -o /nonexistent/dir/t.strokes");
    EXPECT_EQ(missing.exitCode, 4) << missing.output;
    const auto same = runCli("hatch " + torus + " --iso 0 -o " + torus);
    EXPECT_EQ(same.exitCode, 2) << same.output;  // a usage error, as for every command
    EXPECT_TRUE(fileExists(torus));
}

TEST_F(HatchCli, IsoOutsideTheDataWarnsAndWritesAnEmptyFile) {
    test::TempDir out;
    const auto r = runCli("hatch " + torus + " --iso 1000 -o " + out.file("t.strokes"));
    ASSERT_EQ(r.exitCode, 0) << r.output;
    EXPECT_TRUE(contains(r.output, "no seeds: iso 1000 is outside the values")) << r.output;
    EXPECT_TRUE(readStrokeFile(out.file("t.strokes")).strokes.empty());
    // Inside the values but smaller than a voxel: not "outside the range" (issue 18, row 16).
    ASSERT_EQ(runCli("make sphere --spacing 1e8 1e8 1e8 -o " + out.file("s.vdb")).exitCode, 0);
    const auto tiny = runCli("hatch " + out.file("s.vdb") + " --iso 0 -o " + out.file("s.strokes"));
    ASSERT_EQ(tiny.exitCode, 0) << tiny.output;
    EXPECT_TRUE(contains(tiny.output, "smaller than a voxel")) << tiny.output;
}

TEST_F(HatchCli, ActiveTilesStaySparseInHatchAndDraw) {
    // Issue 18, row 7: 7 x 10^10 active voxels in tiles beside the torus, 600 KB on disk;
    // draw took over 10 GB and 60 s, or ended in std::bad_alloc. A tile is constant inside:
    // strokes and silhouettes come from the leaves around the torus.
    test::TempDir out;
    const std::string volume = out.file("tiles.vdb"), strokes = out.file("t.strokes");
    test::writeTorusWithActiveTiles(volume);
    const auto h = runCli("hatch " + volume + " --iso 0 --quiet -o " + strokes);
    ASSERT_EQ(h.exitCode, 0) << h.output;
    EXPECT_GT(readStrokeFile(strokes).strokes.size(), 0u);
    const auto d =
        runCli("draw " + strokes + " --volume " + volume + " --quiet -o " + out.file("t.svg"));
    ASSERT_EQ(d.exitCode, 0) << d.output;
    EXPECT_TRUE(contains(readBytes(out.file("t.svg")), "<path"));
}

TEST_F(HatchCli, StrokesTooWideForTheStrokeFileExitThreeWithoutOutput) {
    // Issue 18, row 8: the torus and a copy 3e8 voxels away; 16-bit positions over that span
    // kept two distinct x values, and the file was written with exit 0.
    test::TempDir out;
    test::writeTwoToriApart(out.file("apart.vdb"), 300000000);
    // Curvature hatching: tone lines 1/150 of the diagonal apart (2e6 voxels) draw nothing.
    const auto r = runCli("hatch " + out.file("apart.vdb") +
                          " --iso 0 --hatching curvature --quiet -o " + out.file("a.strokes"));
    EXPECT_EQ(r.exitCode, 3) << r.output;
    EXPECT_TRUE(contains(r.output, "voxels along x, more than the 8191")) << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
    EXPECT_EQ(listDir(out.path()), std::vector<std::string>{"apart.vdb"});
}

TEST_F(HatchCli, ExportObjAndPly) {
    test::TempDir out;
    ASSERT_EQ(runCli("hatch " + torus + " --iso 0 --quiet -o " + out.file("t.strokes")).exitCode,
              0);
    const auto obj = runCli("export " + out.file("t.strokes") + " -o " + out.file("t.obj"));
    ASSERT_EQ(obj.exitCode, 0) << obj.output;
    EXPECT_TRUE(contains(readBytes(out.file("t.obj")), "\nl "));
    ASSERT_EQ(runCli("export " + out.file("t.strokes") + " -o " + out.file("t.ply")).exitCode, 0);
    EXPECT_EQ(readBytes(out.file("t.ply")).rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
    EXPECT_EQ(runCli("export " + out.file("t.strokes") + " -o " + out.file("t.svg")).exitCode, 2);
    // A damaged stroke file: input error, and no output appears.
    std::string bytes = readBytes(out.file("t.strokes"));
    bytes[bytes.size() / 2] ^= 1;
    test::writeFile(out.file("bad.strokes"), bytes);
    const auto bad = runCli("export " + out.file("bad.strokes") + " -o " + out.file("bad.obj"));
    EXPECT_EQ(bad.exitCode, 3);
    EXPECT_TRUE(contains(bad.output, "checksum"));
    EXPECT_FALSE(fileExists(out.file("bad.obj")));
}

// Issue 16, item 4: --crop removes what lies outside its box (here a second blob in the
// scan's corner, as the out-of-field corners CT scanners leave or a table), cuts what crosses
// it, and no stroke lies outside it. draw, stats and the viewer take the same crop; a crop
// no box can be is refused.
TEST_F(HatchCli, CropRemovesTheCornersAndNoStrokeLiesOutsideIt) {
    test::TempDir out;
    constexpr int n = 64;
    std::string bytes(n * n * n, '\0');
    // Two blurred ellipsoids, the one in the corner half the size.
    auto blob = [](int i, int j, int k, double cx, double cy, double cz, double s) {
        const double r =
            std::sqrt((i - cx) * (i - cx) + (j - cy) * (j - cy) / 0.6 + (k - cz) * (k - cz) / 0.4) /
            s;
        return std::clamp(100.0 * (20.0 - r) + 100.0, 0.0, 200.0);
    };
    for (int k = 0; k < n; ++k)
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                const double v =
                    std::max(blob(i, j, k, 38, 40, 32, 1.0), blob(i, j, k, 11, 11, 32, 0.5));
                bytes[std::size_t((k * n + j) * n + i)] = char(static_cast<unsigned char>(v));
            }
    const std::string raw = out.file("scan.raw");
    test::writeFile(raw, bytes);
    const std::string base = "hatch " + raw + " --dims 64 64 64 --type uint8 --iso 100 --quiet ";
    ASSERT_EQ(runCli(base + "-o " + out.file("whole.strokes")).exitCode, 0);
    const std::string crop = " --crop 22 22 0 63 63 63";
    const auto r = runCli(base + "-o " + out.file("crop.strokes") + crop);
    ASSERT_EQ(r.exitCode, 0) << r.output;
    auto inCorner = [](const StrokeSet& set) {
        return std::count_if(set.positions.begin(), set.positions.end(),
                             [](const openvdb::Vec3d& p) { return p.x() < 21.5 && p.y() < 21.5; });
    };
    const StrokeSet whole = readStrokeFile(out.file("whole.strokes"));
    const StrokeSet cropped = readStrokeFile(out.file("crop.strokes"));
    EXPECT_GT(inCorner(whole), 200);  // the corner blob is hatched without the crop
    EXPECT_EQ(inCorner(cropped), 0);
    ASSERT_GT(cropped.strokes.size(), 100u);  // the other stays, cut at x = 22
    const openvdb::BBoxd box(openvdb::Vec3d(22, 22, 0), openvdb::Vec3d(63, 63, 63));
    for (const openvdb::Vec3d& p : cropped.positions) ASSERT_TRUE(box.isInside(p)) << p;

    const std::string volume = out.file("scan.vdb");  // draw reads files that say what they are
    ASSERT_EQ(runCli("import " + raw + " --dims 64 64 64 --type uint8 -o " + volume).exitCode, 0);
    const auto drawn = runCli("draw " + out.file("crop.strokes") + " --volume " + volume + crop +
                              " --quiet -o " + out.file("crop.svg"));
    EXPECT_EQ(drawn.exitCode, 0) << drawn.output;
    // Drawn over the whole volume, they are strokes of another one (its values differ).
    const auto uncropped = runCli("draw " + out.file("crop.strokes") + " --volume " + volume +
                                  " --quiet -o " + out.file("whole.svg"));
    EXPECT_EQ(uncropped.exitCode, 3) << uncropped.output;
    EXPECT_EQ(runCli("stats " + volume + crop).exitCode, 0);
    for (const char* bad : {" --crop 1 2 3", " --crop 5 0 0 1 1 1", " --crop nan 0 0 1 1 1"}) {
        const auto refused = runCli(base + "-o " + out.file("bad.strokes") + bad);
        EXPECT_EQ(refused.exitCode, 2) << bad << ": " << refused.output;
    }
    EXPECT_FALSE(fileExists(out.file("bad.strokes")));
}

}  // namespace
}  // namespace vdbhatch

namespace vdbhatch {
namespace {

// --lines: a rounded box's 12 edges come out as ridges, stored, exported under `g ridge`,
// drawn in their own layer and written to --lines-obj with the eye; bad lists are usage
// errors before any work.
TEST(FeatureLinesCli, RoundedBoxEdgesFromHatchToDrawing) {
    test::TempDir out;
    const std::string box = out.file("box.vdb");
    ASSERT_EQ(runCli("make rounded-box --half-width 5 -o " + box).exitCode, 0);
    const auto h = runCli("hatch " + box + " --iso 0 --lines ridges,valleys --quiet -o " +
                          out.file("b.strokes") + " --report " + out.file("b.json"));
    ASSERT_EQ(h.exitCode, 0) << h.output;
    const std::string report = readBytes(out.file("b.json"));
    EXPECT_TRUE(contains(report, "\"ridges\": 12")) << report;
    EXPECT_TRUE(contains(report, "\"valleys\": 0")) << report;
    EXPECT_TRUE(contains(report, "\"lines\": \"ridges,valleys\"")) << report;
    const StrokeSet set = readStrokeFile(out.file("b.strokes"));
    EXPECT_EQ(std::count_if(set.strokes.begin(), set.strokes.end(),
                            [](const Stroke& s) { return s.kind == LineKind::Ridge; }),
              12);
    ASSERT_EQ(runCli("export " + out.file("b.strokes") + " -o " + out.file("b.obj")).exitCode, 0);
    EXPECT_TRUE(contains(readBytes(out.file("b.obj")), "\ng ridge\n"));

    const auto d = runCli("draw " + out.file("b.strokes") + " --volume " + box + " -o " +
                          out.file("b.svg") + " --lines-obj " + out.file("lines.obj") +
                          " --report " + out.file("d.json") + " --quiet");
    ASSERT_EQ(d.exitCode, 0) << d.output;
    EXPECT_TRUE(contains(readBytes(out.file("b.svg")), "<g id=\"ridges\" inkscape:groupmode"));
    EXPECT_FALSE(contains(readBytes(out.file("d.json")), "\"ridge_paths\": 0"));
    const std::string obj = readBytes(out.file("lines.obj"));
    EXPECT_EQ(obj.rfind("# eye ", 0), 0u);
    EXPECT_TRUE(contains(obj, "\ng ridge\n"));
    EXPECT_TRUE(contains(obj, "\ng silhouette\n"));
    // --no-lines leaves the layer empty; --kinds draws only what it names.
    ASSERT_EQ(
        runCli("draw " + out.file("b.strokes") + " --volume " + box + " -o " + out.file("n.svg") +
               " --kinds ridge --lines-obj " + out.file("n.obj") + " --quiet")
            .exitCode,
        0);
    const std::string only = readBytes(out.file("n.obj"));
    EXPECT_TRUE(contains(only, "\ng ridge\n"));
    EXPECT_FALSE(contains(only, "g hatch"));
    EXPECT_FALSE(contains(only, "g silhouette"));

    for (const std::string& bad :
         {"hatch " + box + " --iso 0 --lines bumps -o " + out.file("x.strokes"),
          "hatch " + box + " --iso 0 --line-strength -1 -o " + out.file("x.strokes"),
          "draw " + out.file("b.strokes") + " --volume " + box + " -o " + out.file("x.svg") +
              " --kinds hatch,bumps",
          "draw " + out.file("b.strokes") + " --volume " + box + " -o " + out.file("x.svg") +
              " --lines-obj " + out.file("x.svg")}) {
        const auto r = runCli(bad);
        EXPECT_EQ(r.exitCode, 2) << bad << "\n" << r.output;
        EXPECT_FALSE(fileExists(out.file("x.strokes")));
        EXPECT_FALSE(fileExists(out.file("x.svg")));
    }
}

}  // namespace
}  // namespace vdbhatch
