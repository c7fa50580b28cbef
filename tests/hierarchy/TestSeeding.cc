// Seed placement: on the front side, deterministic, denser where the surface is more curved.
#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <vdbhatch/geometry/Derivatives.h>
#include <vdbhatch/geometry/Shapes.h>
#include <vdbhatch/hierarchy/SeedPlacer.h>

#include <cmath>

using namespace vdbhatch;
using openvdb::Vec3d;

namespace {

Shape torusShape() {
    Shape t = Shape::parse("torus");  // R = 30, r = 12
    return t;
}

struct Scene {
    Shape shape;
    Volume volume;
    StatisticsHierarchy hierarchy;
};

Scene levelSetTorus() {
    Scene s{torusShape(), {}, {}};
    s.volume = Volume{makeLevelSet(s.shape), "torus", Polarity::LevelSet};
    s.hierarchy = StatisticsHierarchy::build(s.volume, KernelSpec::parse("bspline"));
    return s;
}

}  // namespace

TEST(TestSeeding, SeedsSitJustOutsideTheSurface) {
    const Scene s = levelSetTorus();
    const KernelSpec k = KernelSpec::parse("bspline");
    const auto seeds = placeSeeds(s.volume, s.hierarchy, 0.0, k, SeedOptions{});
    ASSERT_GT(seeds.size(), 1000u);
    DerivativeSampler sampler(*s.volume.grid, k);
    double meanPhi = 0.0;
    for (const Seed& seed : seeds) {
        // In the reconstructed field: outside (value above iso for a level set), by about
        // the front offset (0.02 voxel) within the tolerance.
        const double v = sampler.atWorld(seed.position).value;
        EXPECT_GT(v, 0.0);
        EXPECT_NEAR(v, 0.02, 0.0101);
        // Against the exact surface: within a tenth of a voxel, normal pointing outward.
        const Derivatives exact = s.shape.at(seed.position);
        EXPECT_LT(std::abs(exact.value), 0.1);
        EXPECT_GT(seed.normal.dot(exact.gradient), 0.999);
        // Near the cell it was drawn for.
        EXPECT_LT((seed.position - (seed.cell.asVec3d() + Vec3d(0.5))).length(), 2.0);
        meanPhi += exact.value;
    }
    EXPECT_GT(meanPhi / static_cast<double>(seeds.size()), 0.0);
}

TEST(TestSeeding, DensityVolumesSeedOnTheLowSide) {
    const Shape sphere = Shape::parse("sphere");
    const Volume v{makeDensity8(sphere), "sphere", Polarity::Density};
    const auto h = StatisticsHierarchy::build(v, KernelSpec::parse("gauss:1"));
    const KernelSpec k = KernelSpec::parse("gauss:1");
    const auto seeds = placeSeeds(v, h, 127.5, k, SeedOptions{});
    ASSERT_GT(seeds.size(), 100u);
    DerivativeSampler sampler(*v.grid, k);
    for (const Seed& seed : seeds) {
        EXPECT_LT(sampler.atWorld(seed.position).value, 127.5);      // outside: lower values
        EXPECT_GT(seed.normal.dot(seed.position.unitSafe()), 0.99);  // out of the sphere
    }
}

TEST(TestSeeding, SameSeedsForAnyThreadCount) {
    const Scene s = levelSetTorus();
    const KernelSpec k = KernelSpec::parse("bspline");
    std::vector<Seed> one, two;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = placeSeeds(s.volume, s.hierarchy, 0.0, k, SeedOptions{});
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        two = placeSeeds(s.volume, s.hierarchy, 0.0, k, SeedOptions{});
    }
    ASSERT_EQ(one.size(), two.size());
    for (size_t i = 0; i < one.size(); ++i) {
        EXPECT_EQ(one[i].cell, two[i].cell);
        EXPECT_EQ(one[i].position, two[i].position);
    }
    // Another user seed gives another arrangement of about the same size.
    SeedOptions other;
    other.userSeed = 7;
    const auto three = placeSeeds(s.volume, s.hierarchy, 0.0, k, other);
    EXPECT_NEAR(double(three.size()), double(one.size()), 0.1 * static_cast<double>(one.size()));
    size_t same = 0;
    for (size_t i = 0; i < std::min(one.size(), three.size()); ++i)
        same += one[i].cell == three[i].cell;
    EXPECT_LT(same, one.size() / 2);
}

// The paper's Figure 1: more seeds per unit area where the surface is more curved. On the
// torus the outer half has mean curvature (1/r + 1/(R+r))/2 = 0.054 at its equator, the inner
// half (1/r - 1/(R-r))/2 = 0.014.
TEST(TestSeeding, DensityTracksCurvature) {
    const Scene s = levelSetTorus();
    const auto seeds =
        placeSeeds(s.volume, s.hierarchy, 0.0, KernelSpec::parse("bspline"), SeedOptions{});
    const double R = s.shape.major, r = s.shape.minor;
    double outer = 0, inner = 0;
    for (const Seed& seed : seeds) {
        (std::hypot(seed.position[0], seed.position[1]) > R ? outer : inner) += 1;
    }
    // Areas of the halves cos(theta) > 0 and < 0: 2 pi r (pi R +- 2 r).
    const double outerArea = 2 * M_PI * r * (M_PI * R + 2 * r);
    const double innerArea = 2 * M_PI * r * (M_PI * R - 2 * r);
    EXPECT_GT((outer / outerArea) / (inner / innerArea), 1.2)
        << outer << " outer, " << inner << " inner seeds";
    // At most one seed per cell the surface crosses.
    EXPECT_LT(outer + inner, outerArea + innerArea);
}

TEST(TestSeeding, DenseModeSeedsEveryCrossedCell) {
    const Scene s = levelSetTorus();
    SeedOptions dense;
    dense.dense = true;
    SeedStats stats;
    const auto seeds =
        placeSeeds(s.volume, s.hierarchy, 0.0, KernelSpec::parse("bspline"), dense, &stats);
    EXPECT_EQ(stats.cellsDrawn, stats.cellsWithSurface);
    EXPECT_EQ(seeds.size() + stats.dropped, stats.cellsDrawn);
    EXPECT_LT(stats.dropped, stats.cellsDrawn / 100);
    const auto sparse =
        placeSeeds(s.volume, s.hierarchy, 0.0, KernelSpec::parse("bspline"), SeedOptions{});
    EXPECT_GT(seeds.size(), sparse.size());
}

TEST(TestSeeding, NoSeedsWithoutASurfaceOrCurvature) {
    const Scene s = levelSetTorus();
    const KernelSpec k = KernelSpec::parse("bspline");
    EXPECT_TRUE(placeSeeds(s.volume, s.hierarchy, 100.0, k, SeedOptions{}).empty());
    EXPECT_TRUE(placeSeeds(s.volume, s.hierarchy, -100.0, k, SeedOptions{}).empty());
    SeedOptions none;
    none.density = 0.0;
    EXPECT_TRUE(placeSeeds(s.volume, s.hierarchy, 0.0, k, none).empty());
    // A plane has no meaningful directions: its regions are cut by curvature, unless dense.
    // (The sampled plane is a finite slab, and its band meets the background at the box's
    // sides: those edges are curved and do get seeds; the flat middle must not.)
    const Volume plane{makeLevelSet(Shape::parse("plane")), "plane", Polarity::LevelSet};
    const auto hp = StatisticsHierarchy::build(plane, k);
    auto middle = [](const std::vector<Seed>& seeds) {
        std::size_t n = 0;
        for (const Seed& seed : seeds) {
            n += std::abs(seed.position[0]) < 14.0 && std::abs(seed.position[1]) < 14.0;
        }
        return n;
    };
    EXPECT_EQ(middle(placeSeeds(plane, hp, 0.0, k, SeedOptions{})), 0u);
    SeedOptions dense;
    dense.dense = true;
    EXPECT_GT(middle(placeSeeds(plane, hp, 0.0, k, dense)), 500u);
}

// The walk follows the surface: a small sphere's seeding visits a tiny part of the regions.
TEST(TestSeeding, WalkVisitsOnlyRegionsNearTheSurface) {
    Shape sphere = Shape::parse("sphere");
    sphere.radius = 10.0;
    const Volume v{makeDensity8(sphere), "sphere", Polarity::Density};
    const auto h = StatisticsHierarchy::build(v, KernelSpec::parse("bspline"));
    SeedStats stats;
    placeSeeds(v, h, 127.5, KernelSpec::parse("bspline"), SeedOptions{}, &stats);
    std::size_t regions = 0;
    for (int l = 1; l <= h.levelCount(); ++l) regions += h.level(l).activeVoxelCount();
    EXPECT_GT(stats.cellsWithSurface, 0u);
    EXPECT_LT(stats.regionsVisited, regions / 2);
}
