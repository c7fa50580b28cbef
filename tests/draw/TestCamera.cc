// The orbit camera (draw/Camera.h): framing a grid's active voxels or its iso-surface, where
// azimuth, elevation (over the full circle), roll, up and zoom put the eye and turn the page,
// how pan slides the picture, the 30-degree field that fits the bounding sphere at zoom 1,
// projection of the target to the page centre (projectToPage), the options that give a
// camera back, and the usage errors for bad requests and image sizes.
#include <gtest/gtest.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/draw/Camera.h>
#include <vdbhatch/draw/LineDrawing.h>
#include <vdbhatch/geometry/SurfaceBounds.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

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

TEST(TestCamera, ElevationRaisesTheEyeTowardsPlusZOverTheFullCircle) {
    Camera c = frameGrid(*twoVoxels());
    c.azimuth = 0.0;
    const double d = expectedDistance(c);
    for (double el : {-60.0, -10.0, 10.0, 30.0, 75.0, 89.0, 90.0, 120.0, 160.0, 180.0, 270.0}) {
        c.elevation = el;
        const double a = el * M_PI / 180.0;
        expectNear(c.eye(), c.centre + glm::dvec3(0.0, -d * std::cos(a), d * std::sin(a)), 1e-9);
    }
    // Straight down, the page's up is the way the eye came from (+y, away from it); over the
    // top at 180 the eye is on the +y side and the picture is upside down.
    c.elevation = 90.0;
    expectNear(c.pageUp(), glm::dvec3(0, 1, 0), 1e-12);
    expectNear(c.pageRight(), glm::dvec3(1, 0, 0), 1e-12);
    c.elevation = 180.0;
    expectNear(c.pageUp(), glm::dvec3(0, 0, -1), 1e-12);
    expectNear(c.pageRight(), glm::dvec3(1, 0, 0), 1e-12);
    // 89, 90, 160 and 180 are four different pictures (issue 16).
    std::vector<glm::dmat4> views;
    for (double el : {89.0, 90.0, 160.0, 180.0}) {
        c.elevation = el;
        views.push_back(c.view());
    }
    for (std::size_t i = 0; i < views.size(); ++i)
        for (std::size_t j = i + 1; j < views.size(); ++j) EXPECT_NE(views[i], views[j]);
}

TEST(TestCamera, RollTurnsThePictureCounterclockwise) {
    Camera c = frameGrid(*twoVoxels());
    const glm::dvec3 p = c.centre + 0.3 * c.radius * c.pageRight() + 0.1 * c.radius * c.pageUp();
    const openvdb::Vec2d q0 = page(c, 400, 400, p) - openvdb::Vec2d(200, 200);
    for (double roll : {90.0, 180.0, -30.0}) {
        c.roll = roll;
        const openvdb::Vec2d q = page(c, 400, 400, p) - openvdb::Vec2d(200, 200);
        // Page y grows downwards: counterclockwise on the page is clockwise in (x, y).
        const double r = -roll * M_PI / 180.0;
        EXPECT_NEAR(q[0], std::cos(r) * q0[0] - std::sin(r) * q0[1], 1e-6) << roll;
        EXPECT_NEAR(q[1], std::sin(r) * q0[0] + std::cos(r) * q0[1], 1e-6) << roll;
    }
    // Roll 180 is the picture upside down: every point goes to the page's opposite side.
    c.roll = 180.0;
    const openvdb::Vec2d q = page(c, 640, 480, p);
    c.roll = 0.0;
    const openvdb::Vec2d q1 = page(c, 640, 480, p);
    EXPECT_NEAR(q[0], 640.0 - q1[0], 1e-6);
    EXPECT_NEAR(q[1], 480.0 - q1[1], 1e-6);
}

TEST(TestCamera, UpTurnsTheOrbitAndMinusZSeesTheFlippedWorldMirrored) {
    Camera c = frameGrid(*twoVoxels());
    Camera flipped = c;
    flipped.up = glm::dvec3(0, 0, -1);
    flipped.centre.z = -c.centre.z;  // the grid flipped in z is framed there
    // The world flipped in z, seen with up -z, is the default picture mirrored left to right
    // (a flip cannot be a turn), with azimuth 0 still on the -y side; angles about -z turn the
    // other way round, so azimuth A there is the default's -A.
    for (double az : {0.0, 30.0, 200.0}) {
        for (double el : {20.0, -45.0}) {
            c.azimuth = -az;
            flipped.azimuth = az;
            c.elevation = flipped.elevation = el;
            for (const glm::dvec3 offset :
                 {glm::dvec3(0.3, 0.1, 0.2), glm::dvec3(-0.2, 0.4, -0.5), glm::dvec3(0.0)}) {
                const glm::dvec3 p = c.centre + c.radius * offset;
                const openvdb::Vec2d q = page(c, 640, 480, p);
                const openvdb::Vec2d f = page(flipped, 640, 480, glm::dvec3(p.x, p.y, -p.z));
                EXPECT_NEAR(f[0], 640.0 - q[0], 1e-6) << az << " " << el;
                EXPECT_NEAR(f[1], q[1], 1e-6) << az << " " << el;
            }
        }
    }
    // Up +y, as in y-up scenes: azimuth 0 looks at the front, from +z along -z.
    Camera y = frameGrid(*twoVoxels());
    y.up = glm::dvec3(0, 1, 0);
    y.azimuth = y.elevation = 0.0;
    expectNear(glm::normalize(y.eye() - y.centre), glm::dvec3(0, 0, 1), 1e-12);
    expectNear(y.pageUp(), glm::dvec3(0, 1, 0), 1e-12);
    expectNear(y.pageRight(), glm::dvec3(1, 0, 0), 1e-12);
    // Close to +y the frame turns smoothly into it.
    y.up = glm::normalize(glm::dvec3(0, 1, 1e-6));
    expectNear(glm::normalize(y.eye() - y.centre), glm::dvec3(0, 0, 1), 1e-5);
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
        for (double el : {-45.0, 0.0, 20.0, 80.0, 135.0}) {
            for (double zoom : {0.5, 1.0, 3.0}) {
                c.azimuth = az;
                c.elevation = el;
                c.zoom = zoom;
                c.roll = el;
                EXPECT_NEAR((page(c, 640, 480, c.target()) - openvdb::Vec2d(320, 240)).length(),
                            0.0, 1e-6)
                    << az << " " << el << " " << zoom;
            }
        }
    }
}

TEST(TestCamera, PanSlidesThePictureByFractionsOfThePage) {
    Camera c = frameGrid(*twoVoxels());
    c.azimuth = 40.0;
    c.elevation = 25.0;
    const glm::dvec3 eye0 = c.eye();
    const glm::dvec3 near = c.centre + 0.5 * c.radius * glm::normalize(c.eye() - c.centre);
    const glm::dvec3 far = c.centre - 0.8 * c.radius * glm::normalize(c.eye() - c.centre);
    std::vector<openvdb::Vec2d> before;
    for (const glm::dvec3& p : {c.centre, near, far}) before.push_back(page(c, 640, 480, p));
    // The view moves right by a quarter of its width and up by a tenth of its height: every
    // point, near or far, slides left by 160 px and down by 48 px; the eye stays.
    c.pan = glm::dvec2(0.25, 0.1);
    expectNear(c.eye(), eye0, 1e-12);
    std::size_t i = 0;
    for (const glm::dvec3& p : {c.centre, near, far}) {
        const openvdb::Vec2d q = page(c, 640, 480, p);
        EXPECT_NEAR(q[0], before[i][0] - 160.0, 1e-6);
        EXPECT_NEAR(q[1], before[i][1] + 48.0, 1e-6);
        ++i;
    }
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

TEST(TestCamera, AimCameraTurnsAndZoomsTheFramedGrid) {
    const auto grid = twoVoxels();
    const Camera framed = frameGrid(*grid);
    CameraRequest r = CameraRequest::orbit(10.0, -5.0, 1.5);
    r.framing = Framing::Active;
    r.roll = 12.0;
    r.pan = glm::dvec2(0.1, -0.2);
    r.up = glm::dvec3(0.0, 0.0, 3.0);  // scaled to unit length
    const Camera c = aimCamera(*grid, 0.5, r);
    expectNear(c.centre, framed.centre, 1e-12);
    EXPECT_EQ(c.radius, framed.radius);
    EXPECT_EQ(c.azimuth, 10.0);
    EXPECT_EQ(c.elevation, -5.0);
    EXPECT_EQ(c.roll, 12.0);
    EXPECT_EQ(c.zoom, 1.5);
    expectNear(c.up, glm::dvec3(0, 0, 1), 1e-15);
    EXPECT_NEAR(glm::length(c.eye() - c.target()), expectedDistance(c), 1e-9);
}

// A small object in a large, faint box: the active box frames the box, the surface frames
// the object (issue 16: a lobster filled 39% of the frame's width).
TEST(TestCamera, SurfaceFramingFitsTheIsoSurfaceNotTheActiveBox) {
    auto grid = openvdb::FloatGrid::create(0.f);
    grid->tree().fill(openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(99)), 1.f, true);
    grid->tree().voxelizeActiveTiles();
    for (int i = 40; i < 50; ++i)
        for (int j = 30; j < 36; ++j)
            for (int k = 60; k < 64; ++k) grid->tree().setValue(openvdb::Coord(i, j, k), 100.f);
    const openvdb::CoordBBox s = isoSurfaceVoxels(*grid, 50.0);
    EXPECT_EQ(s, openvdb::CoordBBox(openvdb::Coord(39, 29, 59), openvdb::Coord(50, 36, 64)));
    const Camera surface = aimCamera(*grid, 50.0, CameraRequest());
    expectNear(surface.centre, glm::dvec3(44.5, 32.5, 61.5), 1e-12);
    EXPECT_NEAR(surface.radius, 0.5 * std::sqrt(11.0 * 11 + 7 * 7 + 5 * 5), 1e-12);
    CameraRequest active;
    active.framing = Framing::Active;
    EXPECT_NEAR(aimCamera(*grid, 50.0, active).radius, 0.5 * std::sqrt(3.0) * 99, 1e-9);
    // No surface at this iso: the active box, not nothing.
    EXPECT_NEAR(aimCamera(*grid, 500.0, CameraRequest()).radius, 0.5 * std::sqrt(3.0) * 99, 1e-9);
    // The same once pruned into tiles: a uniform inside region counts whole.
    auto tiled = openvdb::FloatGrid::create(0.f);
    tiled->tree().fill(openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(15)), 100.f, true);
    EXPECT_EQ(tiled->tree().leafCount(), 0u);
    EXPECT_EQ(isoSurfaceVoxels(*tiled, 50.0),
              openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(15)));
    // A leaf beside an inactive tile (which does not count whole): the edges into the tile
    // through the leaf's low face are found from the leaf.
    auto beside = openvdb::FloatGrid::create(0.f);
    beside->tree().fill(openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(15)), 100.f, false);
    beside->tree().setValueOn(openvdb::Coord(16, 3, 3), 0.f);
    ASSERT_EQ(beside->tree().leafCount(), 1u);
    EXPECT_EQ(isoSurfaceVoxels(*beside, 50.0),
              openvdb::CoordBBox(openvdb::Coord(15, 0, 0), openvdb::Coord(16, 7, 7)));
}

TEST(TestCamera, ArgumentsGiveTheCameraBack) {
    CameraRequest r = CameraRequest::orbit(33.299999999999997, -120.5, 1.0 / 3.0);
    r.roll = 0.1;
    r.pan = glm::dvec2(-0.25, 1e-17);
    r.up = glm::dvec3(0, 1, 0);
    r.framing = Framing::Active;
    const std::string a = r.arguments();
    EXPECT_EQ(a,
              "--azimuth 33.3 --elevation -120.5 --roll 0.1 --zoom 0.3333333333333333 --pan "
              "-0.25 1e-17 --up 0 1 0 --frame active");
    EXPECT_EQ(CameraRequest().arguments(), "--azimuth 30 --elevation 20 --zoom 1");
    Camera c = frameGrid(*twoVoxels());
    c.azimuth = 12.5;
    c.roll = -3.0;
    EXPECT_EQ(requestFor(c, Framing::Surface).arguments(),
              "--azimuth 12.5 --elevation 20 --roll -3 --zoom 1");
}

TEST(TestCamera, BadRequestsAreUsageErrors) {
    const double inf = std::numeric_limits<double>::infinity();
    const double nan = std::numeric_limits<double>::quiet_NaN();
    EXPECT_NO_THROW(CameraRequest::orbit(0.0, 0.0, 1.0).check());
    EXPECT_NO_THROW(CameraRequest::orbit(-720.0, 89.9, 0.01).check());
    EXPECT_NO_THROW(CameraRequest::orbit(1e6, -1e6, 1e3).check());  // any finite angle
    for (double zoom : {0.0, -1.0, nan, inf, -inf}) {
        EXPECT_TRUE(contains(
            errorMessage([&] { CameraRequest::orbit(0, 0, zoom).check(); }, ErrorKind::Usage),
            "zoom"))
            << zoom;
    }
    for (double angle : {nan, inf, -inf}) {
        CameraRequest r;
        r.azimuth = angle;
        EXPECT_TRUE(contains(errorMessage([&] { r.check(); }, ErrorKind::Usage), "azimuth"));
        r = CameraRequest();
        r.roll = angle;
        EXPECT_TRUE(contains(errorMessage([&] { r.check(); }, ErrorKind::Usage), "roll"));
        r = CameraRequest();
        r.pan.y = angle;
        EXPECT_TRUE(contains(errorMessage([&] { r.check(); }, ErrorKind::Usage), "--pan"));
        r = CameraRequest();
        r.up.x = angle;
        EXPECT_TRUE(contains(errorMessage([&] { r.check(); }, ErrorKind::Usage), "--up"));
    }
    CameraRequest zero;
    zero.up = glm::dvec3(0.0);
    EXPECT_TRUE(contains(errorMessage([&] { zero.check(); }, ErrorKind::Usage), "--up"));
    EXPECT_TRUE(contains(errorMessage([&] { parseFraming("box"); }, ErrorKind::Usage), "--frame"));
    const auto grid = twoVoxels();
    errorMessage([&] { aimCamera(*grid, 0.0, CameraRequest::orbit(0.0, 0.0, 0.0)); },
                 ErrorKind::Usage);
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
