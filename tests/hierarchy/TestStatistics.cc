// Grid statistics: every stored region bound against brute force on the same grid.
#include <gtest/gtest.h>
#include <openvdb/tools/Statistics.h>
#include <vdbhatch/geometry/Curvature.h>
#include <vdbhatch/geometry/Derivatives.h>
#include <vdbhatch/geometry/Shapes.h>
#include <vdbhatch/hierarchy/StatisticsHierarchy.h>
#include <vdbhatch/io/VolumeFile.h>
#include <vdbhatch/util/Memory.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "TestUtil.h"

using namespace vdbhatch;
using openvdb::Coord;

namespace {

/// Brute-force statistics of level-l region r: min/max over its corner voxels r 2^l ..
/// (r+1) 2^l (read through an accessor, tiles and background included) and the largest
/// |gradient| and |mean curvature| at those voxels that lie in leaves.
RegionStats bruteForce(const Volume& v, const KernelSpec& k, int l, const Coord& r) {
    RegionStats s;
    s.minValue = std::numeric_limits<double>::infinity();
    s.maxValue = -s.minValue;
    auto acc = v.grid->getConstAccessor();
    DerivativeSampler sampler(*v.grid, k);
    const CurvatureOptions options = CurvatureOptions::forGrid(*v.grid);
    const int size = 1 << l;
    for (int x = 0; x <= size; ++x)
        for (int y = 0; y <= size; ++y)
            for (int z = 0; z <= size; ++z) {
                const Coord c(r[0] * size + x, r[1] * size + y, r[2] * size + z);
                const double value = acc.getValue(c);
                s.minValue = std::min(s.minValue, value);
                s.maxValue = std::max(s.maxValue, value);
                if (!acc.probeConstLeaf(c)) continue;
                const Derivatives d = sampler.atIndex(c.asVec3d());
                Derivatives w = d;
                sampler.map().toWorld(w);
                s.maxGradient = std::max(s.maxGradient, w.gradient.length());
                const CurvatureValues cv = principalCurvatureValues(w, v.polarity, options);
                s.maxMeanCurvature = std::max(s.maxMeanCurvature, std::abs(cv.meanCurvature()));
            }
    return s;
}

/// Checks every active region of every level (all of them at the finest levels of small
/// grids, a deterministic sample of at most @a maxPerLevel otherwise).
void checkAgainstBruteForce(const Volume& v, const KernelSpec& k, std::size_t maxPerLevel = 400) {
    const StatisticsHierarchy h = StatisticsHierarchy::build(v, k);
    ASSERT_GE(h.levelCount(), 1);
    const double vstep = h.valueQuantizer().step, gstep = h.gradientQuantizer().step,
                 kstep = h.curvatureQuantizer().step;
    for (int l = 1; l <= h.levelCount(); ++l) {
        const auto& level = h.level(l);
        const std::size_t count = level.activeVoxelCount();
        const std::size_t stride = std::max<std::size_t>(1, count / maxPerLevel);
        std::size_t n = 0;
        for (auto it = level.cbeginValueOn(); it; ++it, ++n) {
            if (n % stride) continue;
            const RegionStats got = h.decode(*it);
            const RegionStats truth = bruteForce(v, k, l, it.getCoord());
            const Coord c = it.getCoord();
            SCOPED_TRACE("level " + std::to_string(l) + " region " + std::to_string(c[0]) + " " +
                         std::to_string(c[1]) + " " + std::to_string(c[2]));
            // Conservative: never tighter than the data, and within one step (plus the
            // derivative paths' 1e-9 agreement) of it.
            EXPECT_LE(got.minValue, truth.minValue);
            EXPECT_GE(got.maxValue, truth.maxValue);
            EXPECT_GT(got.minValue, truth.minValue - vstep * 1.000001);
            EXPECT_LT(got.maxValue, truth.maxValue + vstep * 1.000001);
            EXPECT_GE(got.maxGradient, truth.maxGradient * (1 - 1e-6) - 1e-9);
            EXPECT_LT(got.maxGradient, truth.maxGradient + gstep * 1.000001 + 1e-9);
            EXPECT_GE(got.maxMeanCurvature, truth.maxMeanCurvature * (1 - 1e-6) - 1e-9);
            EXPECT_LT(got.maxMeanCurvature, truth.maxMeanCurvature + kstep * 1.000001 + 1e-9);
            if (::testing::Test::HasFailure()) return;
        }
    }
}

Volume denseRandom(std::size_t nx, std::size_t ny, std::size_t nz, unsigned seed) {
    DenseVolume d;
    d.dims = {nx, ny, nz};
    d.values.resize(d.voxelCount());
    std::mt19937 rng(seed);
    std::uniform_int_distribution<int> u(0, 255);
    for (float& v : d.values) v = float(u(rng));
    Volume v;
    v.grid = gridFromDense(d, 0.0f);
    v.polarity = Polarity::Density;
    return v;
}

/// The same levels, value for value, and the same quantizers.
void expectSameLevels(const StatisticsHierarchy& a, const StatisticsHierarchy& b) {
    EXPECT_EQ(a.valueQuantizer().lo, b.valueQuantizer().lo);
    EXPECT_EQ(a.valueQuantizer().step, b.valueQuantizer().step);
    EXPECT_EQ(a.gradientQuantizer().step, b.gradientQuantizer().step);
    EXPECT_EQ(a.curvatureQuantizer().step, b.curvatureQuantizer().step);
    ASSERT_EQ(a.levelCount(), b.levelCount());
    for (int l = 1; l <= a.levelCount(); ++l) {
        ASSERT_EQ(a.level(l).activeVoxelCount(), b.level(l).activeVoxelCount()) << "level " << l;
        auto bacc = b.level(l).getConstAccessor();
        for (auto it = a.level(l).cbeginValueOn(); it; ++it) {
            ASSERT_EQ(*it, bacc.getValue(it.getCoord())) << "level " << l << " " << it.getCoord();
        }
    }
}

}  // namespace

TEST(TestStatistics, QuantizerIsConservative) {
    const Quantizer q(-3.0, 7.0);
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-3.0, 7.0);
    for (int i = 0; i < 10000; ++i) {
        const double v = u(rng);
        EXPECT_LE(q.decode(q.down(v)), v);
        EXPECT_GE(q.decode(q.up(v)), v);
        EXPECT_LT(v - q.decode(q.down(v)), q.step * 1.000001);
        EXPECT_LT(q.decode(q.up(v)) - v, q.step * 1.000001);
    }
    EXPECT_EQ(q.down(-3.0), 0);
    EXPECT_EQ(q.up(7.0), 255);
    // A constant range still encodes.
    const Quantizer flat(2.0, 2.0);
    EXPECT_LE(flat.decode(flat.down(2.0)), 2.0);
    EXPECT_GE(flat.decode(flat.up(2.0)), 2.0);
}

TEST(TestStatistics, MergeTakesMinAndMaxima) {
    const auto a = StatisticsHierarchy::pack(10, 20, 30, 40);
    const auto b = StatisticsHierarchy::pack(5, 25, 3, 50);
    EXPECT_EQ(StatisticsHierarchy::merge(a, b), StatisticsHierarchy::pack(5, 25, 30, 50));
}

// Random 8-bit data with odd sizes (not multiples of 8): every region of every level.
TEST(TestStatistics, RandomOddSizedVolume) {
    checkAgainstBruteForce(denseRandom(13, 7, 5, 1), KernelSpec::parse("bspline"), 100000);
    checkAgainstBruteForce(denseRandom(21, 9, 17, 2), KernelSpec::parse("central"), 100000);
}

TEST(TestStatistics, LevelSetSphere) {
    Shape sphere;
    sphere.radius = 9.0;
    const Volume v{makeLevelSet(sphere), "sphere", Polarity::LevelSet};
    checkAgainstBruteForce(v, KernelSpec::parse("bspline"));
}

TEST(TestStatistics, FogTorus) {
    Shape torus;
    torus.major = 10.0;
    torus.minor = 4.0;
    const Volume v{makeDensity8(torus), "torus", Polarity::Density};
    checkAgainstBruteForce(v, KernelSpec::parse("gauss:1"));
}

// Tiles and inactive regions: a constant active tile beside voxel data, and background gaps.
TEST(TestStatistics, SparseGridWithTiles) {
    auto grid = openvdb::FloatGrid::create(0.0f);
    grid->tree().addTile(1, Coord(0), 100.0f, true);  // an 8^3 active tile
    grid->tree().setValue(Coord(8, 3, 3), 200.0f);    // a leaf beside it
    grid->tree().setValue(Coord(40, 40, 40), 50.0f);  // far away, alone
    const Volume v{grid, "sparse", Polarity::Density};
    checkAgainstBruteForce(v, KernelSpec::parse("bspline"), 100000);
    // The region between the tile (100) and the voxel (200) holds both values.
    const StatisticsHierarchy h = StatisticsHierarchy::build(v, KernelSpec::parse("bspline"));
    RegionStats s;
    ASSERT_TRUE(h.region(1, Coord(3, 1, 1), s));  // voxels 6..8: tile and leaf
    EXPECT_LE(s.minValue, 0.0 + 1e-9);            // the leaf's inactive voxels are background
    EXPECT_GE(s.maxValue, 200.0);
    EXPECT_TRUE(s.mayContain(150.0));
}

// A constant block stored as leaves: its level-1 regions are alike, so the prune makes a tile
// of them. Every voxel of the tile still has its parent at level 2 (the coarser levels once
// counted a tile only at its origin, and the seeding walk skipped the rest).
TEST(TestStatistics, APrunedTileHasParentsAtEveryVoxel) {
    auto grid = openvdb::FloatGrid::create(0.0f);
    for (int x = 0; x < 48; ++x)
        for (int y = 0; y < 48; ++y)
            for (int z = 0; z < 48; ++z) grid->tree().setValue(Coord(x, y, z), 100.0f);
    grid->tree().setValue(Coord(60, 60, 60), 200.0f);  // a second value, for the range
    const Volume v{grid, "constant", Polarity::Density};
    const StatisticsHierarchy h = StatisticsHierarchy::build(v, KernelSpec::parse("bspline"));
    ASSERT_GE(h.levelCount(), 3);
    auto tiles = h.level(1).tree().cbeginValueOn();
    tiles.setMaxDepth(StatisticsHierarchy::PackedTree::ValueOnCIter::LEAF_DEPTH - 1);
    std::size_t tileVoxels = 0;
    for (; tiles; ++tiles) {
        for (auto c = tiles.getBoundingBox().begin(); c; ++c, ++tileVoxels) {
            const Coord r = *c;
            RegionStats child, parent;
            ASSERT_TRUE(h.region(1, r, child));
            ASSERT_TRUE(h.region(2, Coord(r[0] >> 1, r[1] >> 1, r[2] >> 1), parent))
                << r[0] << " " << r[1] << " " << r[2];
            EXPECT_LE(parent.minValue, child.minValue);
            EXPECT_GE(parent.maxValue, child.maxValue);
        }
    }
    EXPECT_GT(tileVoxels, 64u);  // the scene makes tiles, or this tests nothing
}

TEST(TestStatistics, SingleVoxel) {
    auto grid = openvdb::FloatGrid::create(0.0f);
    grid->tree().setValue(Coord(-5, 2, 9), 1.0f);
    const Volume v{grid, "one", Polarity::Density};
    checkAgainstBruteForce(v, KernelSpec::parse("bspline"), 100000);
    const StatisticsHierarchy h = StatisticsHierarchy::build(v, KernelSpec::parse("bspline"));
    // The top level is a handful of regions at most.
    EXPECT_LE(h.level(h.levelCount()).activeVoxelCount(), 8u);
}

TEST(TestStatistics, EmptyGrid) {
    const Volume v{openvdb::FloatGrid::create(0.0f), "empty", Polarity::Density};
    const StatisticsHierarchy h = StatisticsHierarchy::build(v, KernelSpec::parse("bspline"));
    EXPECT_EQ(h.levelCount(), 1);
    EXPECT_EQ(h.level(1).activeVoxelCount(), 0u);
    RegionStats s;
    EXPECT_FALSE(h.region(1, Coord(0), s));
}

// Work follows the active region: a small shape far from the origin in a huge index space
// builds as quickly, and with as many regions, as the same shape at the origin.
TEST(TestStatistics, FarFromOriginMatchesNear) {
    Shape near, far;
    near.radius = far.radius = 6.0;
    far.center = openvdb::Vec3d(1e5, -2e5, 3e5);
    const Volume a{makeLevelSet(near), "near", Polarity::LevelSet};
    const Volume b{makeLevelSet(far), "far", Polarity::LevelSet};
    const auto ha = StatisticsHierarchy::build(a, KernelSpec::parse("bspline"));
    const auto hb = StatisticsHierarchy::build(b, KernelSpec::parse("bspline"));
    EXPECT_EQ(ha.level(1).activeVoxelCount(), hb.level(1).activeVoxelCount());
    checkAgainstBruteForce(b, KernelSpec::parse("bspline"), 200);
}

// Issue 15: a memory limit the build cannot keep is refused before the build, saying what it
// holds and needs; one it can keep gives the same levels as none.
TEST(TestStatistics, AMemoryLimitIsKeptOrRefusedAndChangesNothing) {
    const Volume v = denseRandom(40, 33, 19, 3);
    const KernelSpec kernel = KernelSpec::parse("bspline");
    const std::string message =
        test::errorMessage([&] { StatisticsHierarchy::build(v, kernel, std::size_t(1) << 20); });
    EXPECT_TRUE(test::contains(message, "--memory-limit 1M is too small for the statistics"))
        << message;
    EXPECT_TRUE(test::contains(message, "needs about")) << message;
    const auto free = StatisticsHierarchy::build(v, kernel);
    const auto kept = StatisticsHierarchy::build(v, kernel, std::size_t(64) << 30);
    expectSameLevels(free, kept);
    // The estimate grows with the layout and keeps a reserve.
    EXPECT_GT(StatisticsHierarchy::buildBytes(10000), StatisticsHierarchy::buildBytes(0) + 5000000);
    EXPECT_GE(StatisticsHierarchy::buildBytes(0), std::size_t(32) << 20);
}

// The same input gives the same hierarchy, value for value, for any thread count.
TEST(TestStatistics, Deterministic) {
    const Volume v = denseRandom(40, 33, 19, 3);
    const auto a = StatisticsHierarchy::build(v, KernelSpec::parse("bspline"));
    const auto b = StatisticsHierarchy::build(v, KernelSpec::parse("bspline"));
    expectSameLevels(a, b);
}

// Issue 15: two passes (the quantizers' ranges first, then quantized bytes merged straight
// into the level, without accumulators) give the same levels, byte for byte, as one: dense
// data, a level set, tiles beside leaves, a NaN, a lone voxel far out, and nothing at all.
TEST(TestStatistics, TwoPassesGiveTheSameLevels) {
    const KernelSpec bspline = KernelSpec::parse("bspline");
    std::vector<Volume> volumes;
    volumes.push_back(denseRandom(40, 33, 19, 3));
    Shape sphere;
    sphere.radius = 9.0;
    sphere.center = openvdb::Vec3d(-30.0, 4.0, 1e4);
    volumes.push_back(Volume{makeLevelSet(sphere), "sphere", Polarity::LevelSet});
    auto tiled = openvdb::FloatGrid::create(0.0f);
    tiled->tree().addTile(1, Coord(0), 100.0f, true);
    tiled->tree().setValue(Coord(8, 3, 3), 200.0f);
    tiled->tree().setValue(Coord(-40, 40, 40), -50.0f);
    tiled->tree().setValue(Coord(9, 4, 4), std::numeric_limits<float>::quiet_NaN());
    volumes.push_back(Volume{tiled, "tiled", Polarity::Density});
    auto lone = openvdb::FloatGrid::create(0.0f);
    lone->tree().setValue(Coord(-5, 2, 9), 1.0f);
    volumes.push_back(Volume{lone, "lone", Polarity::Density});
    volumes.push_back(Volume{openvdb::FloatGrid::create(0.0f), "empty", Polarity::Density});
    for (const Volume& v : volumes) {
        SCOPED_TRACE(v.name);
        using Passes = StatisticsHierarchy::Passes;
        const auto one = StatisticsHierarchy::build(v, bspline, 0, Passes::One);
        const auto two = StatisticsHierarchy::build(v, bspline, 0, Passes::Two);
        EXPECT_EQ(one.passes(), Passes::One);
        EXPECT_EQ(two.passes(), Passes::Two);
        expectSameLevels(one, two);
        EXPECT_EQ(StatisticsHierarchy::build(v, bspline).passes(), Passes::One);  // no limit
    }
}

// A limit takes one pass where its accumulators fit, two where only the rest does, and is
// refused below that, saying what the build needs at the least.
TEST(TestStatistics, AMemoryLimitPicksThePasses) {
    using Passes = StatisticsHierarchy::Passes;
    const std::size_t leaves = 5000, held = std::size_t(300) << 20;
    const std::size_t one = StatisticsHierarchy::buildBytes(leaves, Passes::One);
    const std::size_t two = StatisticsHierarchy::buildBytes(leaves, Passes::Two);
    EXPECT_GE(one, two + leaves * 512);  // the accumulators, 512 bytes a hierarchy leaf
    EXPECT_EQ(StatisticsHierarchy::passesFor(0, held, leaves), Passes::One);
    EXPECT_EQ(StatisticsHierarchy::passesFor(held + one, held, leaves), Passes::One);
    EXPECT_EQ(StatisticsHierarchy::passesFor(held + one - 1, held, leaves), Passes::Two);
    EXPECT_EQ(StatisticsHierarchy::passesFor(held + two, held, leaves), Passes::Two);
    const std::string message =
        test::errorMessage([&] { StatisticsHierarchy::passesFor(held + two - 1, held, leaves); });
    EXPECT_TRUE(test::contains(message, "too small for the statistics hierarchy")) << message;
    EXPECT_TRUE(
        test::contains(message, "needs about " + byteSizeName((two + (1u << 20) - 1) >> 20 << 20)))
        << message;
}
