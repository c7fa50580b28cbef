// Suggestive contours (issue 14): on the analytic torus seen from 30 degrees above its plane
// they lie on the exact zeros of the radial curvature and face the eye; a sphere, whose kr
// never vanishes, has none; the result does not depend on the thread count.
#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <vdbhatch/draw/SuggestiveContours.h>
#include <vdbhatch/geometry/KernelChoice.h>

#include <cmath>
#include <string>

#include "../trace/FeatureFigures.h"
#include "TestUtil.h"

using namespace vdbhatch;
using openvdb::Vec3d;

namespace {

struct Seen {
    Shape shape;
    Volume volume;
    Vec3d eye;
    std::vector<MeshCurve> curves;
};

Seen suggestive(const char* name, double elevationDegrees,
                int regionLog2 = MeshRegions::kDefaultLog2, SuggestiveStats* stats = nullptr,
                std::size_t memoryLimit = 0) {
    Seen s{Shape::parse(name), {}, {}, {}};
    s.volume = figures::sceneVolume(s.shape, false);
    const KernelSpec kernel = defaultKernel(s.volume);
    const double e = elevationDegrees * M_PI / 180.0;
    s.eye = s.shape.center + 200.0 * Vec3d(0.0, -std::cos(e), std::sin(e));
    const DerivativeSampler sampler(*s.volume.grid, kernel);
    s.curves =
        traceSuggestiveContours(*reconstructedGrid(*s.volume.grid, kernel), 0.0, Polarity::LevelSet,
                                sampler, s.eye, {}, stats, nullptr, regionLog2, memoryLimit);
    return s;
}

}  // namespace

// Measured: median |kr| / |k1| 0.0003, largest 0.001, n.v at least 0.12.
TEST(SuggestiveContours, TheTorusOnesLieOnZerosOfTheRadialCurvature) {
    const Seen s = suggestive("torus", 30.0);
    ASSERT_FALSE(s.curves.empty());
    const figures::RadialFit fit = figures::radialFit(s.curves, s.shape, s.eye);
    EXPECT_GT(fit.length, 8.0);
    EXPECT_LT(fit.quantile(0.5), 0.01);
    EXPECT_LT(fit.quantile(1.0), 0.05);
    EXPECT_GT(fit.minFacing, 0.0);
}

TEST(SuggestiveContours, ASphereHasNone) { EXPECT_TRUE(suggestive("sphere", 30.0).curves.empty()); }

TEST(SuggestiveContours, TheSameForAnyThreadCount) {
    const Seen many = suggestive("torus", 30.0);
    tbb::global_control single(tbb::global_control::max_allowed_parallelism, 1);
    const Seen one = suggestive("torus", 30.0);
    ASSERT_EQ(one.curves.size(), many.curves.size());
    for (std::size_t i = 0; i < one.curves.size(); ++i)
        EXPECT_EQ(one.curves[i].points, many.curves[i].points);
}

TEST(SuggestiveContours, RadialCurvatureIsTheNormalCurvatureAlongTheProjectedView) {
    const Vec3d e1(1, 0, 0), e2(0, 1, 0), n(0, 0, 1);
    EXPECT_NEAR(radialCurvature(2.0, -1.0, e1, e2, n, Vec3d(1, 0, 1).unit()), 2.0, 1e-12);
    EXPECT_NEAR(radialCurvature(2.0, -1.0, e1, e2, n, Vec3d(0, 1, 1).unit()), -1.0, 1e-12);
    // At 45 degrees between e1 and e2: the mean, 0.5.
    EXPECT_NEAR(radialCurvature(2.0, -1.0, e1, e2, n, Vec3d(1, 1, 1).unit()), 0.5, 1e-12);
    EXPECT_TRUE(std::isnan(radialCurvature(2.0, -1.0, e1, e2, n, n)));
}

// Found one region of the mesh at a time, the curves are the same, point for point, for
// regions from 8 to 256 voxels; a limit too small for a region's mesh is refused with its
// message.
TEST(SuggestiveContours, TheSameForAnyRegions) {
    SuggestiveStats wholeStats;
    const Seen whole = suggestive("torus", 30.0, MeshRegions::kDefaultLog2, &wholeStats);
    ASSERT_FALSE(whole.curves.empty());
    for (const int log2 : {3, 4, 5}) {
        SCOPED_TRACE(log2);
        SuggestiveStats stats;
        const Seen regions = suggestive("torus", 30.0, log2, &stats);
        EXPECT_EQ(stats.segments, wholeStats.segments);
        EXPECT_EQ(stats.meshFaces, wholeStats.meshFaces);
        ASSERT_EQ(regions.curves.size(), whole.curves.size());
        for (std::size_t i = 0; i < whole.curves.size(); ++i) {
            EXPECT_EQ(regions.curves[i].points, whole.curves[i].points);
            EXPECT_EQ(regions.curves[i].normals, whole.curves[i].normals);
        }
    }
    const std::string refused = test::errorMessage([] {
        suggestive("torus", 30.0, MeshRegions::kDefaultLog2, nullptr, std::size_t(1) << 20);
    });
    EXPECT_TRUE(test::contains(refused, "suggestive contours"));
}
