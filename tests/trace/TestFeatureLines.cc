// Ridge and valley lines (issue 14) on analytic shapes whose lines are known, with looser
// bounds than bench_features reports: where they lie, that shapes without them give none,
// that noise gives no long ones, and that the result does not depend on the thread count.
#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/geometry/KernelChoice.h>
#include <vdbhatch/trace/FeatureLines.h>

#include "FeatureFigures.h"
#include "TestUtil.h"

using namespace vdbhatch;

namespace {

StrokeSet featureLines(const Volume& v, FeatureLineStats* stats = nullptr,
                       int regionLog2 = MeshRegions::kDefaultLog2, std::size_t memoryLimit = 0) {
    const KernelSpec kernel = defaultKernel(v);
    const double iso = v.polarity == Polarity::LevelSet ? 0.0 : 127.5;
    FeatureLineOptions o;
    o.ridges = o.valleys = true;
    return traceFeatureLines(v, *reconstructedGrid(*v.grid, kernel), iso, kernel, o, stats,
                             regionLog2, memoryLimit);
}

double ellipsoidLength() {
    static const double length =
        figures::lineLength(featureLines(figures::sceneVolume(Shape::parse("ellipsoid"), false)));
    return length;
}

}  // namespace

// An ellipsoid's ridges lie in its symmetry planes (measured: 0.01 voxel float, 0.18 8-bit);
// it is convex, so there are no valleys.
TEST(TestFeatureLines, EllipsoidRidgesLieInItsSymmetryPlanes) {
    const Shape e = Shape::parse("ellipsoid");
    for (bool density : {false, true}) {
        SCOPED_TRACE(density ? "8-bit" : "float");
        const StrokeSet lines = featureLines(figures::sceneVolume(e, density));
        ASSERT_FALSE(lines.strokes.empty());
        EXPECT_LT(figures::meanDistanceToSymmetryPlanes(lines, e.center), density ? 0.5 : 0.2);
        EXPECT_EQ(figures::lineLength(lines, LineKind::Valley), 0.0);
        for (const Stroke& s : lines.strokes) EXPECT_EQ(s.kind, LineKind::Ridge);
    }
    // Float: most of the ellipse through the two longest axes (163 voxels; measured 147).
    EXPECT_GT(ellipsoidLength(), 100.0);
}

// Every edge of a rounded box is one ridge along its fillet's mid-line (measured: all 12
// covered whole, 0.06 voxel from the mid-line float, 0.14 8-bit).
TEST(TestFeatureLines, RoundedBoxEdgesAreRidgesOnTheFilletsMidLine) {
    const Shape box = Shape::parse("rounded-box");
    for (bool density : {false, true}) {
        SCOPED_TRACE(density ? "8-bit" : "float");
        FeatureLineStats stats;
        const StrokeSet lines = featureLines(figures::sceneVolume(box, density), &stats);
        const figures::EdgeCoverage e = figures::roundedBoxEdges(lines, box, 1.0, 1.5);
        for (double c : e.coverage) EXPECT_GT(c, 0.8);
        EXPECT_LT(e.meanDistance, 0.5);
        EXPECT_EQ(stats.kept[0], 12u);
        EXPECT_EQ(stats.kept[1], 0u);
    }
}

// A sphere (umbilic everywhere), a cylinder (constant k1 around it) and a plane have no
// ridges or valleys away from where the data is cut (measured: none at all there).
TEST(TestFeatureLines, ShapesWithoutFeaturesGiveNone) {
    for (const char* name : {"sphere", "cylinder", "plane"}) {
        for (bool density : {false, true}) {
            SCOPED_TRACE(std::string(name) + (density ? " 8-bit" : " float"));
            const Shape s = Shape::parse(name);
            const StrokeSet lines = featureLines(figures::sceneVolume(s, density));
            EXPECT_LE(figures::lineLengthInside(lines, figures::interiorOf(s, ShapeGridOptions{})),
                      0.02 * ellipsoidLength());
        }
    }
}

// Noise of 6 levels on an 8-bit sphere makes no long ridge (measured: none).
TEST(TestFeatureLines, ANoisySphereGivesNoLongRidges) {
    const StrokeSet lines = featureLines(figures::sceneVolume(Shape::parse("sphere"), true, 6.0));
    EXPECT_LT(figures::longestLine(lines), 10.0);
}

TEST(TestFeatureLines, TheSameLinesForAnyThreadCount) {
    const Volume v = figures::sceneVolume(Shape::parse("rounded-box"), true);
    const StrokeSet many = featureLines(v);
    StrokeSet one;
    {
        tbb::global_control single(tbb::global_control::max_allowed_parallelism, 1);
        one = featureLines(v);
    }
    ASSERT_EQ(one.positions.size(), many.positions.size());
    ASSERT_EQ(one.strokes.size(), many.strokes.size());
    for (std::size_t i = 0; i < one.positions.size(); ++i)
        EXPECT_EQ(one.positions[i], many.positions[i]) << i;
}

// The mesh is taken a region at a time; lines that cross regions chain across them, so the
// lines are the same, point for point, for regions of one leaf to the whole scene. The noisy
// sphere has ridges and valleys, most of them short.
TEST(TestFeatureLines, TheSameLinesForAnyRegions) {
    for (const Volume& v : {figures::sceneVolume(Shape::parse("rounded-box"), true),
                            figures::sceneVolume(Shape::parse("sphere"), true, 6.0)}) {
        FeatureLineStats wholeStats;
        const StrokeSet whole = featureLines(v, &wholeStats);
        ASSERT_GT(wholeStats.segments, 0u);
        for (const int log2 : {3, 4, 5}) {
            SCOPED_TRACE(log2);
            FeatureLineStats stats;
            const StrokeSet regions = featureLines(v, &stats, log2);
            EXPECT_EQ(stats.meshTriangles, wholeStats.meshTriangles);
            EXPECT_EQ(stats.segments, wholeStats.segments);
            EXPECT_EQ(stats.kept, wholeStats.kept);
            ASSERT_EQ(regions.strokes.size(), whole.strokes.size());
            for (std::size_t i = 0; i < whole.strokes.size(); ++i) {
                EXPECT_EQ(regions.strokes[i].kind, whole.strokes[i].kind);
                EXPECT_EQ(regions.strokes[i].closed, whole.strokes[i].closed);
            }
            EXPECT_EQ(regions.positions, whole.positions);
            EXPECT_EQ(regions.normals, whole.normals);
        }
    }
    const Volume box = figures::sceneVolume(Shape::parse("rounded-box"), true);
    const std::string refused = test::errorMessage(
        [&] { featureLines(box, nullptr, MeshRegions::kDefaultLog2, std::size_t(1) << 20); });
    EXPECT_TRUE(test::contains(refused, "feature lines"));
}

TEST(TestFeatureLines, LinesAreStrokesOnTheSurface) {
    const Volume v = figures::sceneVolume(Shape::parse("rounded-box"), false);
    const StrokeSet lines = featureLines(v);
    ASSERT_FALSE(lines.strokes.empty());
    DerivativeSampler s(*v.grid, featureLineKernel(defaultKernel(v)));
    for (const Stroke& st : lines.strokes) {
        ASSERT_GE(st.count, 2u);
        EXPECT_FLOAT_EQ(lines.texcoords[st.first], 0.f);
        EXPECT_FLOAT_EQ(lines.texcoords[st.first + st.count - 1], 1.f);
        for (std::uint32_t i = 0; i < st.count; ++i) {
            EXPECT_TRUE(st.cone.contains(lines.normals[st.first + i]));
            EXPECT_LT(std::abs(s.atWorld(lines.positions[st.first + i]).value), 0.01);
        }
    }
}

TEST(TestFeatureLines, TheLinesOption) {
    FeatureLineOptions o;
    parseFeatureLines("ridges,valleys", o);
    EXPECT_TRUE(o.ridges && o.valleys);
    EXPECT_EQ(featureLinesName(o), "ridges,valleys");
    parseFeatureLines("valley", o);
    EXPECT_TRUE(!o.ridges && o.valleys);
    EXPECT_EQ(featureLinesName(o), "valleys");
    parseFeatureLines("none", o);
    EXPECT_EQ(featureLinesName(o), "none");
    for (const char* bad : {"", "ridges,", "silhouettes", "none,ridges", "Ridges"}) {
        EXPECT_TRUE(test::contains(
            test::errorMessage([&] { parseFeatureLines(bad, o); }, ErrorKind::Usage), "--lines"))
            << bad;
    }
}

TEST(TestFeatureLines, SharpeningKernelsFindLinesWithTheBSpline) {
    EXPECT_EQ(featureLineKernel(KernelSpec::parse("bspline-qi")).name(), "bspline");
    EXPECT_EQ(featureLineKernel(KernelSpec::parse("catmull-rom")).name(), "bspline");
    EXPECT_EQ(featureLineKernel(KernelSpec::parse("central")).name(), "bspline");
    EXPECT_EQ(featureLineKernel(KernelSpec::parse("gauss:1.5")).name(), "gauss:1.5");
    EXPECT_EQ(featureLineKernel(KernelSpec::parse("bspline")).name(), "bspline");
}
