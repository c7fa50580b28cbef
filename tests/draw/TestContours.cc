// Occluding contours (draw/Contours.h) against the analytic answer: for a sphere of radius r
// seen from an eye at distance D from its centre, the contour is the circle where n.v = 0, in
// the plane r^2 / D from the centre towards the eye, of radius r sqrt(1 - r^2 / D^2). Checked
// for points, normals, closed loops, statistics, both polarities, a torus's two loops, no
// contour from inside, and the same output for any thread count.
#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <vdbhatch/draw/Contours.h>
#include <vdbhatch/geometry/Shapes.h>

#include <algorithm>
#include <cmath>

namespace vdbhatch {
namespace {

using openvdb::Vec3d;

struct Scene {
    Shape shape;
    openvdb::FloatGrid::Ptr grid;
    Polarity polarity = Polarity::LevelSet;
    double iso = 0.0;
    KernelSpec kernel = KernelSpec::parse("bspline");

    std::vector<ContourLine> contours(const Vec3d& eye, ContourStats* stats = nullptr) const {
        const DerivativeSampler normals(*grid, kernel);
        return traceContours(*grid, iso, polarity, normals, eye, stats);
    }
};

Scene levelSet(const std::string& name) {
    Scene s;
    s.shape = Shape::parse(name);
    ShapeGridOptions g;
    g.halfWidth = 4.0;
    s.grid = makeLevelSet(s.shape, g);
    return s;
}

Scene density(const std::string& name) {
    Scene s;
    s.shape = Shape::parse(name);
    s.grid = makeDensity8(s.shape);
    s.polarity = Polarity::Density;
    s.iso = 127.5;
    return s;
}

std::size_t pointCount(const std::vector<ContourLine>& lines) {
    std::size_t n = 0;
    for (const ContourLine& l : lines) n += l.points.size();
    return n;
}

/// Checks that @a lines are one closed loop on the analytic contour circle of the sphere
/// (radius r, centre c) seen from @a eye, with outward normals perpendicular to the view.
void expectSphereContour(const std::vector<ContourLine>& lines, const Shape& sphere,
                         const Vec3d& eye, double tolerance) {
    ASSERT_EQ(lines.size(), 1u);
    const ContourLine& line = lines.front();
    EXPECT_TRUE(line.closed);
    ASSERT_GT(line.points.size(), 50u);
    ASSERT_EQ(line.normals.size(), line.points.size());
    const double r = sphere.radius;
    const Vec3d toEye = eye - sphere.center;
    const double D = toEye.length();
    const Vec3d axis = toEye / D;
    const double planeOffset = r * r / D, circleRadius = r * std::sqrt(1.0 - r * r / (D * D));
    double turned = 0.0;
    for (std::size_t i = 0; i < line.points.size(); ++i) {
        const Vec3d p = line.points[i];
        const Vec3d q = p - sphere.center;
        EXPECT_NEAR(q.length(), r, tolerance) << "off the sphere at " << p;
        EXPECT_NEAR(q.dot(axis), planeOffset, tolerance) << "off the contour's plane at " << p;
        EXPECT_NEAR((q - axis * q.dot(axis)).length(), circleRadius, tolerance) << p;
        const Vec3d n(line.normals[i]);
        EXPECT_NEAR(n.length(), 1.0, 1e-5);
        EXPECT_GT(n.dot(q.unit()), 0.999) << "normal not outward at " << p;
        EXPECT_NEAR(n.dot((eye - p).unit()), 0.0, 0.01) << "n.v not zero at " << p;
        // Consecutive points (the last joining the first) are close: one loop, no jumps.
        const Vec3d next = line.points[(i + 1) % line.points.size()];
        EXPECT_LT((next - p).length(), 1.5) << "gap after " << p;
        // The angle the loop turns about the view axis, point to point.
        const Vec3d a = q - axis * q.dot(axis), b = (next - sphere.center);
        const Vec3d bp = b - axis * b.dot(axis);
        turned += std::atan2(axis.dot(a.cross(bp)), a.dot(bp));
    }
    EXPECT_NEAR(std::abs(turned), 2.0 * M_PI, 1e-6) << "the loop does not go round once";
}

TEST(TestContours, ASphereLevelSetGivesTheAnalyticCircle) {
    const Scene s = levelSet("sphere");
    const Vec3d eye(0, -100, 0);
    expectSphereContour(s.contours(eye), s.shape, eye, 0.05);
}

TEST(TestContours, TheCircleTurnsWithTheEye) {
    const Scene s = levelSet("sphere");
    for (const Vec3d& eye : {Vec3d(100, 0, 0), Vec3d(0, 0, -60), Vec3d(-50, 40, 70)}) {
        SCOPED_TRACE(eye);
        expectSphereContour(s.contours(eye), s.shape, eye, 0.05);
    }
}

TEST(TestContours, ANearEyeSeesASmallerCircleNearerToIt) {
    const Scene s = levelSet("sphere");
    // D = 25: the plane is 16 from the centre, the circle's radius 12.
    const Vec3d eye(0, -25, 0);
    const std::vector<ContourLine> lines = s.contours(eye);
    expectSphereContour(lines, s.shape, eye, 0.05);
    ASSERT_EQ(lines.size(), 1u);
    EXPECT_NEAR(lines[0].points[0][1], -16.0, 0.05);
}

TEST(TestContours, ADensityVolumeGivesTheSameCircleWithOutwardNormals) {
    const Scene s = density("sphere");
    const Vec3d eye(0, -100, 0);
    // The 8-bit volume's iso-surface is the sphere to within its quantization.
    expectSphereContour(s.contours(eye), s.shape, eye, 0.15);
}

TEST(TestContours, StatisticsCountTheMeshAndTheSegments) {
    const Scene s = levelSet("sphere");
    ContourStats stats;
    const std::vector<ContourLine> lines = s.contours(Vec3d(0, -100, 0), &stats);
    // The sphere's mesh: area 4 pi r^2 = 5027 voxel faces, give or take, two triangles each.
    EXPECT_GT(stats.meshFaces, 6000u);
    EXPECT_LT(stats.meshFaces, 20000u);
    // A closed loop of n points has n segments.
    EXPECT_EQ(stats.segments, pointCount(lines));
    // Without stats the same lines come out.
    const std::vector<ContourLine> again = s.contours(Vec3d(0, -100, 0));
    ASSERT_EQ(again.size(), lines.size());
    EXPECT_EQ(again[0].points, lines[0].points);
}

TEST(TestContours, AnEyeInsideTheObjectSeesNoContour) {
    const Scene s = levelSet("sphere");
    ContourStats stats;
    const std::vector<ContourLine> lines = s.contours(Vec3d(1, 2, 3), &stats);
    EXPECT_TRUE(lines.empty());
    EXPECT_GT(stats.meshFaces, 0u);
    EXPECT_EQ(stats.segments, 0u);
}

TEST(TestContours, ActiveTilesAreNotMeshedVoxelByVoxel) {
    // Issue 18, row 7: volumeToMesh meshed the six faces of an active root tile voxel by voxel,
    // 10^8 quads and over 10 GB. Tile faces are flat walls: the mesh follows the leaves, so the
    // torus beside a 4096^3 tile of inside values and a 128^3 one of outside values has the
    // mesh and the contours of the torus alone.
    const Scene alone = levelSet("torus");
    Scene tiled = alone;
    tiled.grid = alone.grid->deepCopy();
    const float outside = tiled.grid->background();
    tiled.grid->tree().addTile(3, openvdb::Coord(4096, 0, 0), -outside, true);
    tiled.grid->tree().addTile(2, openvdb::Coord(0, 0, 256), outside, true);
    const Vec3d eye(300.0, -200.0, 150.0);
    ContourStats a, b;
    const std::vector<ContourLine> expected = alone.contours(eye, &a);
    const std::vector<ContourLine> got = tiled.contours(eye, &b);
    ASSERT_GT(a.meshFaces, 0u);
    EXPECT_EQ(b.meshFaces, a.meshFaces);
    EXPECT_EQ(b.segments, a.segments);
    EXPECT_EQ(got.size(), expected.size());
}

TEST(TestContours, AnEmptyGridGivesNothing) {
    const openvdb::FloatGrid::Ptr grid = openvdb::FloatGrid::create(3.f);
    const DerivativeSampler normals(*grid, KernelSpec::parse("bspline"));
    ContourStats stats;
    stats.meshFaces = 99;
    EXPECT_TRUE(
        traceContours(*grid, 0.0, Polarity::LevelSet, normals, Vec3d(0, -100, 0), &stats).empty());
    EXPECT_EQ(stats.meshFaces, 0u);
}

TEST(TestContours, ATorusFromAboveHasTwoLoopsWhereTheNormalIsPerpendicularToTheView) {
    const Scene s = levelSet("torus");  // R 30, r 12, axis z
    const Vec3d eye(0, 0, 400);
    const std::vector<ContourLine> lines = s.contours(eye);
    ASSERT_EQ(lines.size(), 2u);
    std::vector<double> meanRho;
    for (const ContourLine& line : lines) {
        EXPECT_TRUE(line.closed);
        ASSERT_GT(line.points.size(), 50u);
        double sum = 0.0;
        for (std::size_t i = 0; i < line.points.size(); ++i) {
            const Vec3d p = line.points[i];
            const Derivatives d = s.shape.at(p);
            EXPECT_NEAR(d.value, 0.0, 0.05) << "off the torus at " << p;
            const Vec3d n = d.gradient.unit();
            EXPECT_NEAR(n.dot((eye - p).unit()), 0.0, 0.02) << "n.v not zero at " << p;
            EXPECT_GT(Vec3d(line.normals[i]).dot(n), 0.999) << p;
            sum += std::hypot(p[0], p[1]);
        }
        meanRho.push_back(sum / double(line.points.size()));
    }
    // Near the outer and inner equators, rho = R + r and R - r (a distant eye sees them; this
    // one, 400 away, tilts the tangent rays by up to 6 degrees).
    std::sort(meanRho.begin(), meanRho.end());
    EXPECT_NEAR(meanRho[0], 18.0, 0.5);
    EXPECT_NEAR(meanRho[1], 42.0, 0.5);
}

// DISABLED: a bug in makeLevelSet (geometry/Shapes.cc), not in traceContours. The cylinder's
// narrow band is open where the sampled box cuts it (z = +-26), so signedFloodFill cannot
// tell its inside from its outside: tiles deep inside come out +halfWidth (e.g. voxel
// (-8, -6, -20), 10 inside, holds +5) and meet -halfWidth voxels of the band and other tiles.
// volumeToMesh then finds iso-surfaces inside the cylinder, and their contours come out
// with the real ones: 9 lines, 268 points off the surface, instead of the two generators.
// Enable once the cylinder's level set has a consistent inside (e.g. capped, or filled from
// phi's sign rather than by signedFloodFill).
TEST(TestContours, DISABLED_ACylinderSideOnHasTwoStraightContoursOnItsSurface) {
    const Scene s = levelSet("cylinder");  // radius 20, axis z, z in [-26, 26]
    const Vec3d eye(0, -100, 0);
    const std::vector<ContourLine> lines = s.contours(eye);
    ASSERT_EQ(lines.size(), 2u);
    const double x = 20.0 * std::sqrt(1.0 - 0.04);  // where the tangent planes hold the eye
    for (const ContourLine& line : lines) {
        EXPECT_FALSE(line.closed);
        for (const Vec3d& p : line.points) {
            EXPECT_NEAR(std::hypot(p[0], p[1]), 20.0, 0.05) << p;
            EXPECT_NEAR(std::abs(p[0]), x, 0.05) << p;
            EXPECT_NEAR(p[1], -4.0, 0.05) << p;
        }
    }
}

TEST(TestContours, TheOutputIsTheSameForOneAndTwoThreads) {
    const Scene s = levelSet("torus");
    const Vec3d eye(-60, -90, 45);
    std::vector<ContourLine> one, two;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = s.contours(eye);
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        two = s.contours(eye);
    }
    ASSERT_FALSE(one.empty());
    ASSERT_EQ(one.size(), two.size());
    for (std::size_t i = 0; i < one.size(); ++i) {
        EXPECT_EQ(one[i].points, two[i].points);
        EXPECT_EQ(one[i].normals, two[i].normals);
        EXPECT_EQ(one[i].closed, two[i].closed);
    }
}

}  // namespace
}  // namespace vdbhatch
