// The volume fingerprint (Volume.h) and what it is for: strokes traced on one volume are not
// drawn over another that has the same box and transform but other values (issue 16, item 6).
#include <gtest/gtest.h>
#include <openvdb/tools/LevelSetSphere.h>
#include <tbb/global_control.h>
#include <vdbhatch/Volume.h>
#include <vdbhatch/io/VolumeFile.h>
#include <vdbhatch/trace/StrokeFile.h>
#include <vdbhatch/trace/StrokeSet.h>

#include <string>

#include "TestUtil.h"

namespace vdbhatch {
namespace {

using test::contains;
using test::errorMessage;
using test::runCli;

openvdb::FloatGrid::Ptr sphere() {
    initialize();
    return openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(10.f, openvdb::Vec3f(0), 1.f,
                                                                    3.f);
}

TEST(TestVolumeFingerprint, SameForAnyThreadCountAndChangedByAnyValueOrTile) {
    const auto g = sphere();
    const std::string all = volumeFingerprint(*g);
    {
        tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
        EXPECT_EQ(volumeFingerprint(*g), all);
    }
    EXPECT_EQ(all.size(), 16u);
    EXPECT_EQ(volumeFingerprint(*g->deepCopy()), all);

    auto value = g->deepCopy();
    const openvdb::Coord c = g->tree().cbeginLeaf()->beginValueOn().getCoord();
    value->tree().setValueOnly(c, value->tree().getValue(c) + 1e-6f);
    EXPECT_NE(volumeFingerprint(*value), all);

    auto state = g->deepCopy();
    state->tree().setValueOff(c);
    EXPECT_NE(volumeFingerprint(*state), all);

    auto tile = g->deepCopy();
    tile->tree().addTile(1, openvdb::Coord(800, 0, 0), 3.f, false);
    EXPECT_NE(volumeFingerprint(*tile), all);
}

// The box and the transform agree, one value does not: draw refused nothing before and drew
// the strokes over the wrong scan; now both it and the viewer (without --force) refuse.
TEST(TestVolumeFingerprint, StrokesTracedOnOtherValuesAreRefused) {
    test::TempDir dir;
    const std::string traced = dir.file("traced.vdb"), other = dir.file("other.vdb");
    const std::string strokes = dir.file("s.strokes");
    ASSERT_EQ(runCli("make torus --half-width 5 -o " + traced).exitCode, 0);
    ASSERT_EQ(runCli("hatch " + traced + " --iso 0 --quiet -o " + strokes).exitCode, 0);
    Volume v = loadVolume(traced);
    const openvdb::Coord c = v.grid->tree().cbeginLeaf()->beginValueOn().getCoord();
    v.grid->tree().setValueOnly(c, v.grid->tree().getValue(c) * 0.5f);
    writeVdb(other, v.grid);

    const StrokeSet set = readStrokeFile(strokes);
    EXPECT_NO_THROW(checkTracedOn(set, *loadVolume(traced).grid, strokes, traced));
    const std::string msg =
        errorMessage([&] { checkTracedOn(set, *loadVolume(other).grid, strokes, other); });
    EXPECT_TRUE(contains(msg, "other values")) << msg;

    const auto draw = runCli("draw " + strokes + " --volume " + other + " -o " + dir.file("d.svg"));
    EXPECT_EQ(draw.exitCode, 3) << draw.output;
    EXPECT_TRUE(contains(draw.output, "other values")) << draw.output;
    EXPECT_FALSE(test::fileExists(dir.file("d.svg")));
    EXPECT_EQ(
        runCli("draw " + strokes + " --volume " + traced + " -o " + dir.file("d.svg")).exitCode, 0);

#ifdef VDBHATCH_VIEW
    const std::string view = std::string(VDBHATCH_VIEW) + " " + other + " --strokes " + strokes +
                             " --size 64x64 --quiet --render ";
    const auto refused = test::runCommand(view + dir.file("v.png"));
    EXPECT_EQ(refused.exitCode, 3) << refused.output;
    EXPECT_TRUE(contains(refused.output, "other values")) << refused.output;
    const auto forced = test::runCommand(view + dir.file("f.png") + " --force");
    EXPECT_EQ(forced.exitCode, 0) << forced.output;
    EXPECT_TRUE(test::fileExists(dir.file("f.png")));
#endif
}

}  // namespace
}  // namespace vdbhatch
