// Makes a sphere level set with the installed library and checks its curvature: exit 0 when
// k1 is 1/r at a point on the surface.
#include <vdbhatch/Curvature.h>
#include <vdbhatch/Probe.h>
#include <vdbhatch/Shapes.h>

#include <cmath>
#include <cstdio>

int main() {
    vdbhatch::Shape sphere;
    sphere.radius = 10.0;
    const vdbhatch::Volume volume{vdbhatch::makeLevelSet(sphere), "sphere",
                                  vdbhatch::Polarity::LevelSet};
    const auto r = vdbhatch::probePoints(volume, vdbhatch::KernelSpec::parse("bspline"),
                                         {openvdb::Vec3d(10.0, 0.3, 0.2)});
    std::printf("k1 = %g\n", r[0].curvature.k1);
    return std::abs(r[0].curvature.k1 - 0.1) < 0.005 ? 0 : 1;
}
