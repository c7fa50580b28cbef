#include <vdbhatch/geometry/Curvature.h>
#include <vdbhatch/util/ValueRange.h>

#include <cmath>

namespace vdbhatch {

using openvdb::Vec3d;

CurvatureOptions CurvatureOptions::forGrid(const openvdb::FloatGrid& grid) {
    const auto range = gridValueRange(grid);
    return forRange(range.min(), range.max(), LinearMap(grid.transform()).minVoxelSize());
}

CurvatureOptions CurvatureOptions::forVolume(const Volume& volume) {
    const auto range = valueRange(volume);
    return forRange(range.min(), range.max(), LinearMap(volume.grid->transform()).minVoxelSize());
}

CurvatureOptions CurvatureOptions::forRange(float lo, float hi, double voxel) {
    CurvatureOptions o;
    double range = static_cast<double>(hi) - static_cast<double>(lo);
    // A constant grid scales by its value; Inf values (possible only through the library: files
    // are masked on load) must not switch every gradient off, so they leave only zero flagged.
    if (!(range > 0.0)) range = std::abs(double(hi));
    if (!(range > 0.0) || !std::isfinite(range)) range = 1e-30;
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

/// The outward unit normal and the factor side/|g| that turns P H P into the geometry tensor;
/// returns the flags that leave no normal (kNoGradient, kNonFinite) or 0.
std::uint32_t outwardNormal(const Derivatives& d, Polarity polarity,
                            const CurvatureOptions& options, Vec3d& n, double& scale) {
    if (!finite(d)) return kNonFinite | kNoGradient;
    const double gl = d.gradient.length();
    if (!(gl > options.minGradient) || !(gl > 0.0) || !std::isfinite(gl)) return kNoGradient;
    // Normal out of the object: along +g for level sets, -g for density (docs/ARCHITECTURE.md:
    // conventions).
    const double side = polarity == Polarity::LevelSet ? 1.0 : -1.0;
    scale = side / gl;
    n = d.gradient * scale;
    return 0;
}

/// Orders the eigenvalues mean +- half by magnitude (k1 first) and sets the shape flags.
CurvatureValues orderedValues(double mean, double half, const CurvatureOptions& options) {
    CurvatureValues v;
    v.k1 = mean >= 0.0 ? mean + half : mean - half;
    v.k2 = mean >= 0.0 ? mean - half : mean + half;
    if (!std::isfinite(v.k1) || !std::isfinite(v.k2)) return {0.0, 0.0, kNonFinite | kNoGradient};
    if (std::abs(v.k1) < options.flatCurvature) v.flags |= kFlat;
    if (2.0 * half <= options.umbilicTolerance * std::abs(v.k1)) v.flags |= kUmbilic;
    return v;
}

}  // namespace

CurvatureSample principalCurvatures(const Derivatives& d, Polarity polarity,
                                    const CurvatureOptions& options) {
    CurvatureSample s;
    Vec3d n;
    double scale = 0.0;
    if ((s.flags = outwardNormal(d, polarity, options, n, scale)) != 0) return s;
    // Geometry tensor G = -P H P / |g| (Kindlmann et al. 2003) with the sign of the outward
    // normal folded into scale, in a tangent basis (u, v).
    const Vec3d u = perpendicular(n);
    const Vec3d v = n.cross(u);
    const Vec3d Hu = d.hessian * u, Hv = d.hessian * v;
    const double a = scale * u.dot(Hu), b = scale * 0.5 * (u.dot(Hv) + v.dot(Hu)),
                 c = scale * v.dot(Hv);
    const double mean = 0.5 * (a + c);
    const double half = std::sqrt(0.25 * (a - c) * (a - c) + b * b);
    const CurvatureValues values = orderedValues(mean, half, options);
    if (values.flags & kNonFinite) {
        s.flags = values.flags;
        return s;
    }
    // Eigenvector of the larger eigenvalue mean + half, from whichever row of
    // (A - lambda I) is better conditioned; (1, 0) when A is a multiple of I.
    double x = a >= c ? 0.5 * (a - c) + half : b;
    double y = a >= c ? b : 0.5 * (c - a) + half;
    const double len = std::sqrt(x * x + y * y);
    if (len > 0.0) {
        const double inv = 1.0 / len;
        x *= inv;
        y *= inv;
    } else {
        x = 1.0;
        y = 0.0;
    }
    const Vec3d eMax = x * u + y * v;
    s.k1 = values.k1;
    s.k2 = values.k2;
    s.flags = values.flags;
    s.normal = n;
    s.e1 = mean >= 0.0 ? eMax : n.cross(eMax);
    s.e2 = n.cross(s.e1);
    return s;
}

double curvatureChangeAlongE1(const Derivatives3& d, const CurvatureSample& sample,
                              Polarity polarity) {
    if (!sample.hasDirections()) return 0.0;
    const double gl = d.gradient.length();
    if (!(gl > 0.0)) return 0.0;
    const Vec3d& e = sample.e1;
    const Vec3d He = d.hessian * e;
    const double side = polarity == Polarity::LevelSet ? 1.0 : -1.0;
    return side / gl * (d.along(e) - 3.0 * e.dot(He) * d.gradient.dot(He) / (gl * gl));
}

CurvatureValues principalCurvatureValues(const Derivatives& d, Polarity polarity,
                                         const CurvatureOptions& options) {
    Vec3d n;
    double scale = 0.0;
    if (const std::uint32_t f = outwardNormal(d, polarity, options, n, scale)) return {0, 0, f};
    // With P = I - n n^T: tr(PHP) = tr H - n.Hn and |PHP|^2 = |H|^2 - 2|Hn|^2 + (n.Hn)^2;
    // the two tangent eigenvalues follow from their sum and the sum of their squares.
    const openvdb::math::Mat3d& H = d.hessian;
    const Vec3d Hn = H * n;
    const double nHn = n.dot(Hn);
    double h2 = 0.0;
    for (int i = 0; i < 9; ++i) h2 += H.asPointer()[i] * H.asPointer()[i];
    const double trace = scale * (H(0, 0) + H(1, 1) + H(2, 2) - nHn);
    const double frob2 = scale * scale * (h2 - 2.0 * Hn.lengthSqr() + nHn * nHn);
    const double mean = 0.5 * trace;
    const double half = std::sqrt(std::max(0.0, 0.5 * frob2 - mean * mean));
    return orderedValues(mean, half, options);
}

}  // namespace vdbhatch
