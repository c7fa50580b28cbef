#include "Curvature.h"

#include <openvdb/tools/Statistics.h>

#include <cmath>

namespace vdbhatch {

using openvdb::Vec3d;

CurvatureOptions CurvatureOptions::forGrid(const openvdb::FloatGrid& grid) {
    CurvatureOptions o;
    float lo = grid.background(), hi = grid.background();
    if (grid.activeVoxelCount() > 0) {
        const auto ex = openvdb::tools::minMax(grid.tree());
        lo = std::min(lo, ex.min());
        hi = std::max(hi, ex.max());
    }
    const double voxel = LinearMap(grid.transform()).minVoxelSize();
    double range = static_cast<double>(hi) - static_cast<double>(lo);
    if (!(range > 0.0) || !std::isfinite(range)) range = std::max(std::abs(double(hi)), 1e-300);
    o.minGradient = 1e-6 * range / voxel;
    o.flatCurvature = 1e-3 / voxel;
    return o;
}

namespace {

bool finite(const Derivatives& d) {
    double s = d.value + d.gradient[0] + d.gradient[1] + d.gradient[2];
    for (int i = 0; i < 9; ++i) s += d.hessian.asPointer()[i];
    return std::isfinite(s);
}

/// A unit vector perpendicular to unit @a n, continuous except near n = -z (Duff et al. 2017).
Vec3d perpendicular(const Vec3d& n) {
    const double sign = std::copysign(1.0, n[2]);
    const double a = -1.0 / (sign + n[2]);
    const double b = n[0] * n[1] * a;
    return Vec3d(1.0 + sign * n[0] * n[0] * a, sign * b, -sign * n[0]);
}

}  // namespace

CurvatureSample principalCurvatures(const Derivatives& d, Polarity polarity,
                                    const CurvatureOptions& options) {
    CurvatureSample s;
    if (!finite(d)) {
        s.flags = kNonFinite | kNoGradient;
        return s;
    }
    const double gl = d.gradient.length();
    if (!(gl > options.minGradient) || !(gl > 0.0) || !std::isfinite(gl)) {
        s.flags = kNoGradient;
        return s;
    }
    // Normal out of the object: along +g for level sets, -g for density (DESIGN).
    const double side = polarity == Polarity::LevelSet ? 1.0 : -1.0;
    const Vec3d n = side * d.gradient / gl;
    const Vec3d u = perpendicular(n);
    const Vec3d v = n.cross(u);
    // Geometry tensor G = -P H P / |g| with n pointing along -g for density; in the tangent
    // basis (u, v) of the outward normal the sign folds into one factor.
    const Vec3d Hu = d.hessian * u, Hv = d.hessian * v;
    const double scale = side / gl;
    const double a = scale * u.dot(Hu), b = scale * 0.5 * (u.dot(Hv) + v.dot(Hu)),
                 c = scale * v.dot(Hv);
    const double mean = 0.5 * (a + c);
    const double half = std::hypot(0.5 * (a - c), b);
    const double phi = 0.5 * std::atan2(2.0 * b, a - c);  // direction of the larger eigenvalue
    const Vec3d eMax = std::cos(phi) * u + std::sin(phi) * v;
    const Vec3d eMin = n.cross(eMax);
    if (mean >= 0.0) {
        s.k1 = mean + half;
        s.k2 = mean - half;
        s.e1 = eMax;
    } else {
        s.k1 = mean - half;
        s.k2 = mean + half;
        s.e1 = eMin;
    }
    s.normal = n;
    s.e2 = n.cross(s.e1);
    if (!std::isfinite(s.k1) || !std::isfinite(s.k2)) {
        s = CurvatureSample();
        s.flags = kNonFinite | kNoGradient;
        return s;
    }
    if (std::abs(s.k1) < options.flatCurvature) s.flags |= kFlat;
    if (2.0 * half <= options.umbilicTolerance * std::abs(s.k1)) s.flags |= kUmbilic;
    return s;
}

}  // namespace vdbhatch
