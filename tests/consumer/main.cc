// Uses the installed library and its draw target: exit 0 when the curvature of a sphere level
// set is 1/r at a point on the surface and the camera that frames it projects its centre to
// the middle of the page.
#include <vdbhatch/Version.h>
#include <vdbhatch/draw/Camera.h>
#include <vdbhatch/draw/LineDrawing.h>
#include <vdbhatch/geometry/Curvature.h>
#include <vdbhatch/geometry/Probe.h>
#include <vdbhatch/geometry/Shapes.h>

#include <cmath>
#include <cstdio>

int main() {
    vdbhatch::Shape sphere;
    sphere.radius = 10.0;
    const vdbhatch::Volume volume{vdbhatch::makeLevelSet(sphere), "sphere",
                                  vdbhatch::Polarity::LevelSet};
    const auto r = vdbhatch::probePoints(volume, vdbhatch::KernelSpec::parse("bspline"),
                                         {openvdb::Vec3d(10.0, 0.3, 0.2)});
    const vdbhatch::Camera camera = vdbhatch::frameGrid(*volume.grid);
    openvdb::Vec2d page;
    const bool inFront =
        vdbhatch::projectToPage(camera.viewProjection(1.0), 100, 100, openvdb::Vec3d(0.0), page);
    std::printf("vdbhatch %s: k1 = %g, centre at (%g, %g)\n", vdbhatch::kVersion, r[0].curvature.k1,
                page[0], page[1]);
    const bool centred =
        inFront && std::abs(page[0] - 50.0) < 2.0 && std::abs(page[1] - 50.0) < 2.0;
    return std::abs(r[0].curvature.k1 - 0.1) < 0.005 && centred ? 0 : 1;
}
