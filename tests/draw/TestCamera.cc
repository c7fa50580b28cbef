// The orbit camera (draw/Camera.h): framing a grid's active voxels, where azimuth, elevation,
// zoom and pan put the eye and the target, the 30-degree field that fits the bounding
// sphere at zoom 1, projection of the target to the page centre (projectToPage), and the
// usage errors for bad orbits and image sizes.
#include <gtest/gtest.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/draw/Camera.h>
#include <vdbhatch/draw/LineDrawing.h>

#include <cmath>
#include <limits>

#include "TestUtil.h"

namespace vdbhatch {
namespace {

using test::contains;
using test::errorMessage;

/// Two active voxels, (-4, 2, 0) and (10, 6, 8), at voxel size 0.5 and offset (1, -2, 3):
/// world corners (-1, -1, 3) and (6, 1, 7).
openvdb::FloatGrid::Ptr twoVoxels() {
    auto grid = openvdb::FloatGrid::create(0.f);
    grid->tree().setValue(openvdb::Coord(-4, 2, 0), 1.f);
    grid->tree().setValue(openvdb::Coord(10, 6, 8), 1.f);
    openvdb::math::Mat4d m = openvdb::math::Mat4d::identity();
    m.preScale(openvdb::Vec3d(0.5));
    m.postTranslate(openvdb::Vec3d(1, -2, 3));
    grid->setTransform(openvdb::math::Transform::createLinearTransform(m));
    return grid;
}

void expectNear(const glm::dvec3& a, const glm::dvec3& b, double tol) {
    EXPECT_NEAR(a.x, b.x, tol);
    EXPECT_NEAR(a.y, b.y, tol);
    EXPECT_NEAR(a.z, b.z, tol);
}

/// Eye to target, as the camera sets it: radius / sin(fov / 2) / zoom.
double expectedDistance(const Camera& c) {
    return c.radius / std::sin(0.5 * c.fovDegrees * M_PI / 180.0) / c.zoom;
}

openvdb::Vec2d page(const Camera& c, int w, int h, const glm::dvec3& p) {
    openvdb::Vec2d q(-1.0);
    EXPECT_TRUE(
        projectToPage(c.viewProjection(double(w) / h), w, h, openvdb::Vec3d(p.x, p.y, p.z), q));
    return q;
}

TEST(TestCamera, FrameGridCentresTheActiveVoxelsInWorldSpace) {
    const Camera c = frameGrid(*twoVoxels());
    expectNear(c.centre, glm::dvec3(2.5, 0.0, 5.0), 1e-12);
    EXPECT_NEAR(c.radius, 0.5 * std::sqrt(49.0 + 4.0 + 16.0), 1e-12);
    // The default angles and a unit zoom.
    EXPECT_EQ(c.azimuth, 30.0);
    EXPECT_EQ(c.elevation, 20.0);
    EXPECT_EQ(c.zoom, 1.0);
    expectNear(c.target(), c.centre, 1e-12);
}

TEST(TestCamera, FrameGridOfAnEmptyGridIsOneVoxelAtTheOrigin) {
    auto grid = openvdb::FloatGrid::create(0.f);
    grid->setTransform(openvdb::math::Transform::createLinearTransform(2.0));
    const Camera c = frameGrid(*grid);
    expectNear(c.centre, glm::dvec3(0.0), 1e-12);
    EXPECT_GT(c.radius, 0.0);
    EXPECT_TRUE(std::isfinite(c.radius));
    const glm::dvec3 eye = c.eye();
    EXPECT_TRUE(std::isfinite(eye.x) && std::isfinite(eye.y) && std::isfinite(eye.z));
}

TEST(TestCamera, AzimuthZeroPutsTheEyeOnTheMinusYSide) {
    Camera c = frameGrid(*twoVoxels());
    c.azimuth = 0.0;
    c.elevation = 0.0;
    const double d = expectedDistance(c);
    expectNear(c.eye(), c.centre + glm::dvec3(0.0, -d, 0.0), 1e-9);
    // Turning about z keeps the height and the distance: 90 degrees is the +x side, 180 +y.
    c.azimuth = 90.0;
    expectNear(c.eye(), c.centre + glm::dvec3(d, 0.0, 0.0), 1e-9);
    c.azimuth = 180.0;
    expectNear(c.eye(), c.centre + glm::dvec3(0.0, d, 0.0), 1e-9);
    c.azimuth = -90.0;
    expectNear(c.eye(), c.centre + glm::dvec3(-d, 0.0, 0.0), 1e-9);
    c.azimuth = 360.0;
    expectNear(c.eye(), c.centre + glm::dvec3(0.0, -d, 0.0), 1e-9);
}

TEST(TestCamera, ElevationRaisesTheEyeTowardsPlusZ) {
    Camera c = frameGrid(*twoVoxels());
    c.azimuth = 0.0;
    const double d = expectedDistance(c);
    for (double el : {-60.0, -10.0, 10.0, 30.0, 75.0}) {
        c.elevation = el;
        const double a = el * M_PI / 180.0;
        expectNear(c.eye(), c.centre + glm::dvec3(0.0, -d * std::cos(a), d * std::sin(a)), 1e-9);
    }
    // Clamped short of the poles, where "up" would be undefined.
    c.elevation = 89.0;
    const glm::dvec3 top = c.eye();
    c.elevation = 120.0;
    expectNear(c.eye(), top, 1e-9);
    c.elevation = -89.0;
    const glm::dvec3 bottom = c.eye();
    c.elevation = -400.0;
    expectNear(c.eye(), bottom, 1e-9);
    EXPECT_GT(top.z, c.centre.z + 0.99 * d);
    EXPECT_LT(bottom.z, c.centre.z - 0.99 * d);
}

TEST(TestCamera, ZoomShrinksTheDistanceAndEnlargesThePicture) {
    Camera c = frameGrid(*twoVoxels());
    c.azimuth = 35.0;
    c.elevation = 25.0;
    const double d1 = glm::length(c.eye() - c.target());
    EXPECT_NEAR(d1, expectedDistance(c), 1e-9);
    // A point in the plane through the target, perpendicular to the view: its offset from the
    // page centre scales with the zoom.
    const glm::dvec3 forward = glm::normalize(c.target() - c.eye());
    const glm::dvec3 side = glm::normalize(glm::cross(forward, glm::dvec3(0, 0, 1)));
    const glm::dvec3 p = c.centre + 0.3 * c.radius * side;
    const double off1 = (page(c, 400, 400, p) - openvdb::Vec2d(200, 200)).length();
    c.zoom = 2.0;
    EXPECT_NEAR(glm::length(c.eye() - c.target()), 0.5 * d1, 1e-9);
    const double off2 = (page(c, 400, 400, p) - openvdb::Vec2d(200, 200)).length();
    EXPECT_GT(off1, 1.0);
    EXPECT_NEAR(off2, 2.0 * off1, 1e-6);
    c.zoom = 0.25;
    EXPECT_NEAR(glm::length(c.eye() - c.target()), 4.0 * d1, 1e-9);
}

TEST(TestCamera, AtZoomOneTheBoundingSphereFitsTheView) {
    Camera c = frameGrid(*twoVoxels());
    c.azimuth = -20.0;
    c.elevation = 40.0;
    // The sphere's tangent point in the view's vertical plane sits on the page's top edge:
    // seen from distance r / sin(15 deg), the sphere subtends exactly the half field of 15.
    const glm::dvec3 toEye = glm::normalize(c.eye() - c.centre);
    const glm::dvec3 right = glm::normalize(glm::cross(-toEye, glm::dvec3(0, 0, 1)));
    const glm::dvec3 up = glm::cross(right, -toEye);
    const double a = (90.0 - 0.5 * c.fovDegrees) * M_PI / 180.0;  // at the centre: 75 degrees
    const glm::dvec3 top = c.centre + c.radius * (std::cos(a) * toEye + std::sin(a) * up);
    const openvdb::Vec2d q = page(c, 300, 300, top);
    EXPECT_NEAR(q[0], 150.0, 1e-6);
    EXPECT_NEAR(q[1], 0.0, 1e-6);
    const glm::dvec3 bottom = c.centre + c.radius * (std::cos(a) * toEye - std::sin(a) * up);
    EXPECT_NEAR(page(c, 300, 300, bottom)[1], 300.0, 1e-6);
}

TEST(TestCamera, TheTargetProjectsToThePageCentre) {
    Camera c = frameGrid(*twoVoxels());
    for (double az : {0.0, 30.0, 145.0, -80.0}) {
        for (double el : {-45.0, 0.0, 20.0, 80.0}) {
            for (double zoom : {0.5, 1.0, 3.0}) {
                c.azimuth = az;
                c.elevation = el;
                c.zoom = zoom;
                c.pan = glm::dvec2(0.0);
                EXPECT_NEAR((page(c, 640, 480, c.target()) - openvdb::Vec2d(320, 240)).length(),
                            0.0, 1e-6)
                    << az << " " << el << " " << zoom;
                // With a pan the target moves off the centre, and it still projects there.
                c.pan = glm::dvec2(0.4, -0.25);
                EXPECT_NEAR((page(c, 640, 480, c.target()) - openvdb::Vec2d(320, 240)).length(),
                            0.0, 1e-6);
            }
        }
    }
}

TEST(TestCamera, PanMovesTheTargetInTheViewPlane) {
    Camera c = frameGrid(*twoVoxels());
    const glm::dvec3 eye0 = c.eye();
    c.pan = glm::dvec2(0.5, 0.0);
    const glm::dvec3 shift = c.target() - c.centre;
    EXPECT_NEAR(glm::length(shift), 0.5 * c.radius, 1e-9);
    EXPECT_NEAR(glm::dot(shift, glm::normalize(c.centre - eye0)), 0.0, 1e-9);
    expectNear(c.eye() - eye0, shift, 1e-9);  // the eye moves with it: the view only slides
    // Panning right moves the picture left: the centre now projects left of the page centre.
    const openvdb::Vec2d q = page(c, 400, 400, c.centre);
    EXPECT_LT(q[0], 199.0);
    EXPECT_NEAR(q[1], 200.0, 1e-6);
    c.pan = glm::dvec2(0.0, 0.5);
    const openvdb::Vec2d r = page(c, 400, 400, c.centre);
    EXPECT_NEAR(r[0], 200.0, 1e-6);
    EXPECT_GT(r[1], 201.0);  // panned up: the centre drops (page y grows downwards)
}

TEST(TestCamera, ViewMapsTheEyeToTheOriginLookingDownMinusZ) {
    Camera c = frameGrid(*twoVoxels());
    c.azimuth = 70.0;
    c.elevation = -15.0;
    const glm::dmat4 v = c.view();
    const glm::dvec3 e = c.eye();
    const glm::dvec4 eye = v * glm::dvec4(e, 1.0);
    expectNear(glm::dvec3(eye), glm::dvec3(0.0), 1e-9);
    const glm::dvec4 t = v * glm::dvec4(c.target(), 1.0);
    expectNear(glm::dvec3(t), glm::dvec3(0.0, 0.0, -expectedDistance(c)), 1e-9);
    // World +z appears upwards on the page.
    const openvdb::Vec2d lo = page(c, 200, 200, c.centre);
    const openvdb::Vec2d hi = page(c, 200, 200, c.centre + glm::dvec3(0, 0, 0.2 * c.radius));
    EXPECT_LT(hi[1], lo[1]);
}

TEST(TestCamera, ProjectToPageRefusesPointsBehindTheEye) {
    Camera c = frameGrid(*twoVoxels());
    const glm::dvec3 e = c.eye(), behind = e + (e - c.target());
    openvdb::Vec2d q;
    EXPECT_FALSE(projectToPage(c.viewProjection(1.0), 100, 100,
                               openvdb::Vec3d(behind.x, behind.y, behind.z), q));
    EXPECT_TRUE(projectToPage(c.viewProjection(1.0), 100, 100,
                              openvdb::Vec3d(0.5 * (e + c.target()).x, 0.5 * (e + c.target()).y,
                                             0.5 * (e + c.target()).z),
                              q));
}

TEST(TestCamera, OrbitCameraTurnsAndZoomsTheFramedGrid) {
    const auto grid = twoVoxels();
    const Camera framed = frameGrid(*grid);
    const Camera c = orbitCamera(*grid, 10.0, -5.0, 1.5);
    expectNear(c.centre, framed.centre, 1e-12);
    EXPECT_EQ(c.radius, framed.radius);
    EXPECT_EQ(c.azimuth, 10.0);
    EXPECT_EQ(c.elevation, -5.0);
    EXPECT_EQ(c.zoom, 1.5);
    EXPECT_NEAR(glm::length(c.eye() - c.target()), expectedDistance(c), 1e-9);
}

TEST(TestCamera, CheckOrbitRefusesBadValuesWithAUsageError) {
    const double inf = std::numeric_limits<double>::infinity();
    const double nan = std::numeric_limits<double>::quiet_NaN();
    EXPECT_NO_THROW(checkOrbit(0.0, 0.0, 1.0));
    EXPECT_NO_THROW(checkOrbit(-720.0, 89.9, 0.01));
    EXPECT_NO_THROW(checkOrbit(1e6, -1e6, 1e3));  // any finite angle: they wrap or clamp
    for (double zoom : {0.0, -1.0, nan, inf, -inf}) {
        EXPECT_TRUE(
            contains(errorMessage([&] { checkOrbit(0.0, 0.0, zoom); }, ErrorKind::Usage), "zoom"))
            << zoom;
    }
    for (double angle : {nan, inf, -inf}) {
        EXPECT_TRUE(contains(errorMessage([&] { checkOrbit(angle, 0.0, 1.0); }, ErrorKind::Usage),
                             "azimuth"));
        EXPECT_TRUE(contains(errorMessage([&] { checkOrbit(0.0, angle, 1.0); }, ErrorKind::Usage),
                             "elevation"));
    }
    const auto grid = twoVoxels();
    errorMessage([&] { orbitCamera(*grid, 0.0, 0.0, 0.0); }, ErrorKind::Usage);
    errorMessage([&] { orbitCamera(*grid, nan, 0.0, 1.0); }, ErrorKind::Usage);
}

TEST(TestCamera, ParseImageSizeReadsWidthAndHeight) {
    int w = 0, h = 0;
    parseImageSize("640x480", w, h);
    EXPECT_EQ(w, 640);
    EXPECT_EQ(h, 480);
    parseImageSize("16x16384", w, h);
    EXPECT_EQ(w, 16);
    EXPECT_EQ(h, 16384);
    parseImageSize("16384x16", w, h);
    EXPECT_EQ(w, 16384);
    EXPECT_EQ(h, 16);
}

TEST(TestCamera, ParseImageSizeRefusesBadSizesWithAUsageError) {
    for (const char* bad :
         {"15x100", "100x15", "16385x100", "100x16385", "0x0", "-20x30", "640x", "x480", "640",
          "640x480x3", "640x480 ", "640X480", "640*480", "abc", "", "1e3x100", "640x480px"}) {
        int w = 0, h = 0;
        const std::string message =
            errorMessage([&] { parseImageSize(bad, w, h); }, ErrorKind::Usage);
        EXPECT_TRUE(contains(message, "--size")) << bad;
        EXPECT_TRUE(contains(message, "'" + std::string(bad) + "'")) << bad;
    }
}

}  // namespace
}  // namespace vdbhatch
