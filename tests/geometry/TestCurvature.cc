// Principal curvatures: exact on analytic derivatives of known shapes (signs, directions,
// flags, polarity, scale, bad input), then measured on sampled level sets and 8-bit density
// volumes through probePoints, where each tolerance is a few times the error observed.
#include <gtest/gtest.h>
#include <openvdb/openvdb.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/geometry/Curvature.h>
#include <vdbhatch/geometry/Derivatives.h>
#include <vdbhatch/geometry/KernelChoice.h>
#include <vdbhatch/geometry/Probe.h>
#include <vdbhatch/geometry/Shapes.h>
#include <vdbhatch/io/VolumeFile.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace vdbhatch {
namespace {

using openvdb::Coord;
using openvdb::Vec3d;
using openvdb::math::Mat3d;

constexpr double kPi = 3.14159265358979323846;

/// Prints measured errors when VDBHATCH_TEST_VERBOSE is set (how the tolerances were chosen).
void report(const std::string& what, double value) {
    if (std::getenv("VDBHATCH_TEST_VERBOSE"))
        std::printf("  [measured] %s: %.4g\n", what.c_str(), value);
}

/// Thresholds like forGrid() gives a unit-voxel grid, so kFlat can fire on analytic input.
CurvatureOptions analyticOptions() {
    CurvatureOptions o;
    o.flatCurvature = 1e-3;
    return o;
}

/// Angle in degrees between two directions, ignoring sign (principal directions are axes).
double axisAngleDeg(const Vec3d& a, const Vec3d& b) {
    // atan2 of |a x b| and |a . b| resolves small angles (acos stops at ~1e-6 degrees).
    return std::atan2(a.cross(b).length(), std::abs(a.dot(b))) * 180.0 / kPi;
}

bool allFinite(const CurvatureSample& s) {
    double sum = s.k1 + s.k2;
    for (int i = 0; i < 3; ++i) sum += s.e1[i] + s.e2[i] + s.normal[i];
    return std::isfinite(sum);
}

/// (e1, e2, normal) is a right-handed orthonormal frame.
void expectFrame(const CurvatureSample& s, double tol = 1e-12) {
    EXPECT_NEAR(s.e1.length(), 1.0, tol);
    EXPECT_NEAR(s.e2.length(), 1.0, tol);
    EXPECT_NEAR(s.normal.length(), 1.0, tol);
    EXPECT_NEAR(s.e1.dot(s.e2), 0.0, tol);
    EXPECT_NEAR(s.e1.dot(s.normal), 0.0, tol);
    EXPECT_NEAR(s.e2.dot(s.normal), 0.0, tol);
    EXPECT_LT((s.e1.cross(s.e2) - s.normal).length(), tol * 10);
}

/// The flag bits must follow the documented thresholds exactly.
void expectConsistentFlags(const CurvatureSample& s, const CurvatureOptions& o) {
    if (s.flags & (kNoGradient | kNonFinite)) return;
    EXPECT_EQ((s.flags & kFlat) != 0, std::abs(s.k1) < o.flatCurvature) << s.k1;
    const bool umbilic = std::abs(s.k1 - s.k2) <= o.umbilicTolerance * std::abs(s.k1) * (1 + 1e-9);
    const bool clearly = std::abs(s.k1 - s.k2) <= o.umbilicTolerance * std::abs(s.k1) * (1 - 1e-9);
    if (clearly) {
        EXPECT_TRUE(s.flags & kUmbilic) << s.k1 << " " << s.k2;
    }
    if (!umbilic) {
        EXPECT_FALSE(s.flags & kUmbilic) << s.k1 << " " << s.k2;
    }
    EXPECT_GE(std::abs(s.k1), std::abs(s.k2));
}

Derivatives negated(const Derivatives& d) {
    Derivatives n;
    n.value = -d.value;
    n.gradient = -d.gradient;
    n.hessian = d.hessian * -1.0;
    return n;
}

Derivatives scaled(const Derivatives& d, double s) {
    Derivatives n;
    n.value = d.value * s;
    n.gradient = d.gradient * s;
    n.hessian = d.hessian * s;
    return n;
}

/// Checks everything that must hold for any finite input with a usable gradient: e1, e2 are
/// eigenvectors of the tangent curvature tensor side * P H P / |g| with eigenvalues k1, k2,
/// the normal is its null direction, and the values-only solver agrees.
void expectEigenpairs(const Derivatives& d, Polarity pol, const CurvatureSample& s) {
    const double side = pol == Polarity::LevelSet ? 1.0 : -1.0;
    const double gl = d.gradient.length();
    const Vec3d n = side * d.gradient / gl;
    EXPECT_LT((s.normal - n).length(), 1e-12);
    Mat3d P = Mat3d::identity();
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) P(r, c) -= n[r] * n[c];
    const Mat3d T = P * d.hessian * P * (side / gl);
    double scale = 0.0;
    for (int i = 0; i < 9; ++i) scale = std::max(scale, std::abs(T.asPointer()[i]));
    const double tol = 1e-10 * (scale + 1e-300);
    EXPECT_LT((T * s.e1 - s.k1 * s.e1).length(), tol);
    EXPECT_LT((T * s.e2 - s.k2 * s.e2).length(), tol);
    const CurvatureValues v = principalCurvatureValues(d, pol, analyticOptions());
    EXPECT_NEAR(v.k1, s.k1, 1e-7 * (scale + 1e-300));
    EXPECT_NEAR(v.k2, s.k2, 1e-7 * (scale + 1e-300));
}

// ---------------------------------------------------------------------------------------
// Analytic derivatives

TEST(Curvature, SphereIsUmbilicWithOneOverR) {
    Shape sphere;
    sphere.kind = ShapeKind::Sphere;
    sphere.radius = 20.0;
    sphere.center = Vec3d(3.0, -2.0, 5.0);
    std::mt19937 rng(1);
    std::normal_distribution<double> g;
    for (int i = 0; i < 100; ++i) {
        Vec3d dir(g(rng), g(rng), g(rng));
        dir.normalize();
        const double dist = 20.0 + (i % 5 - 2) * 1.5;  // on and off the surface
        const Derivatives d = sphere.at(sphere.center + dir * dist);
        const CurvatureSample s = principalCurvatures(d, Polarity::LevelSet, analyticOptions());
        EXPECT_NEAR(s.k1, 1.0 / dist, 1e-12);
        EXPECT_NEAR(s.k2, 1.0 / dist, 1e-12);
        EXPECT_TRUE(s.flags & kUmbilic);
        EXPECT_FALSE(s.flags & (kNoGradient | kFlat | kNonFinite));
        EXPECT_FALSE(s.hasDirections());
        EXPECT_LT((s.normal - dir).length(), 1e-12);  // outward
        expectFrame(s);
        expectEigenpairs(d, Polarity::LevelSet, s);
    }
}

/// Exact derivatives of the cylinder phi = sqrt(x^2 + y^2) - r (axis z), written out here.
Derivatives cylinderDerivatives(const Vec3d& p, double r) {
    Derivatives d;
    const double rho = std::hypot(p[0], p[1]);
    const Vec3d n(p[0] / rho, p[1] / rho, 0.0);
    d.value = rho - r;
    d.gradient = n;
    for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2; ++j) d.hessian(i, j) = ((i == j ? 1.0 : 0.0) - n[i] * n[j]) / rho;
    return d;
}

TEST(Curvature, CylinderDirections) {
    for (int i = 0; i < 36; ++i) {
        const double phi = 2.0 * kPi * i / 36.0 + 0.01;
        const Vec3d p(20.0 * std::cos(phi), 20.0 * std::sin(phi), -7.0 + i);
        const Derivatives d = cylinderDerivatives(p, 20.0);
        const CurvatureSample s = principalCurvatures(d, Polarity::LevelSet, analyticOptions());
        EXPECT_NEAR(s.k1, 1.0 / 20.0, 1e-12);
        EXPECT_NEAR(s.k2, 0.0, 1e-12);
        EXPECT_TRUE(s.hasDirections()) << s.flags;
        EXPECT_LT(axisAngleDeg(s.e1, Vec3d(-std::sin(phi), std::cos(phi), 0.0)), 1e-6);
        EXPECT_LT(axisAngleDeg(s.e2, Vec3d(0, 0, 1)), 1e-6);
        expectFrame(s);
        expectEigenpairs(d, Polarity::LevelSet, s);
    }
}

// LIBRARY BUG (reported, not fixed here): Shape::at() for ShapeKind::Cylinder returns the
// derivatives of a sphere through (x, y, 0) (Shapes.cc: cylinder() calls sphere()), so its
// Hessian has H_zz = 1/rho instead of 0, and the analytic cylinder reads as an umbilic with
// k1 = k2 = 1/r. Values and gradients are right, so makeLevelSet/makeDensity8 cylinders are
// fine (see CurvatureSampled.CylinderLevelSet); only code that uses Shape::at() as the exact
// reference (tests, benchmarks' truth) gets the wrong curvature.
TEST(Curvature, ShapeCylinderHessian) {
    const Shape cyl = Shape::parse("cylinder");
    for (const Vec3d& p : {Vec3d(20, 0, 3), Vec3d(0, -20, -5), Vec3d(12, 16, 0)}) {
        const Derivatives d = cyl.at(p);
        const Derivatives e = cylinderDerivatives(p, cyl.radius);
        EXPECT_NEAR(d.value, e.value, 1e-12);
        EXPECT_LT((d.gradient - e.gradient).length(), 1e-12);
        for (int i = 0; i < 9; ++i) {
            EXPECT_NEAR(d.hessian.asPointer()[i], e.hessian.asPointer()[i], 1e-12)
                << p << " entry " << i;
        }
        const CurvatureSample s = principalCurvatures(d, Polarity::LevelSet, analyticOptions());
        EXPECT_NEAR(s.k2, 0.0, 1e-12) << p;
        EXPECT_FALSE(s.flags & kUmbilic) << p;
    }
}

/// A point of the torus (axis z) at tube angle theta and azimuth phi, offset along the normal.
struct TorusPoint {
    Vec3d p, normal, meridian, parallel;
    double k1, k2;
};

TorusPoint torusPoint(double R, double r, double theta, double phi, double offset = 0.0) {
    TorusPoint t;
    const double rr = r + offset;
    const double ring = R + rr * std::cos(theta);
    t.p = Vec3d(ring * std::cos(phi), ring * std::sin(phi), rr * std::sin(theta));
    t.normal =
        Vec3d(std::cos(theta) * std::cos(phi), std::cos(theta) * std::sin(phi), std::sin(theta));
    t.meridian =
        Vec3d(-std::sin(theta) * std::cos(phi), -std::sin(theta) * std::sin(phi), std::cos(theta));
    t.parallel = Vec3d(-std::sin(phi), std::cos(phi), 0.0);
    t.k1 = 1.0 / rr;
    t.k2 = std::cos(theta) / ring;
    return t;
}

TEST(Curvature, TorusMeridianAndParallel) {
    Shape torus;
    torus.kind = ShapeKind::Torus;
    torus.major = 30.0;
    torus.minor = 12.0;
    for (int i = 0; i < 24; ++i) {
        for (int j = 0; j < 7; ++j) {
            const double theta = 2.0 * kPi * i / 24.0 + 0.013;
            const double phi = 2.0 * kPi * j / 7.0 + 0.2;
            const double offset = (j % 3 - 1) * 2.0;
            const TorusPoint t = torusPoint(30.0, 12.0, theta, phi, offset);
            const Derivatives d = torus.at(t.p);
            const CurvatureSample s = principalCurvatures(d, Polarity::LevelSet, analyticOptions());
            SCOPED_TRACE("theta=" + std::to_string(theta) + " phi=" + std::to_string(phi));
            EXPECT_NEAR(s.k1, t.k1, 1e-12);
            EXPECT_NEAR(s.k2, t.k2, 1e-12);
            EXPECT_LT(axisAngleDeg(s.e1, t.meridian), 1e-6);
            EXPECT_LT(axisAngleDeg(s.e2, t.parallel), 1e-6);
            EXPECT_LT((s.normal - t.normal).length(), 1e-12);
            // Outer half convex (k2 > 0), inner half saddle-shaped (k2 < 0).
            EXPECT_EQ(s.k2 > 0, std::cos(theta) > 0);
            EXPECT_TRUE(s.hasDirections()) << s.flags;
            expectFrame(s);
            expectEigenpairs(d, Polarity::LevelSet, s);
        }
    }
}

TEST(Curvature, EllipsoidGaussianAndMeanCurvature) {
    Shape e;
    e.kind = ShapeKind::Ellipsoid;
    e.axes = Vec3d(30.0, 22.0, 15.0);
    const double a = 30.0, b = 22.0, c = 15.0, abc2 = a * a * b * b * c * c;
    std::mt19937 rng(3);
    std::normal_distribution<double> g;
    for (int i = 0; i < 100; ++i) {
        Vec3d u(g(rng), g(rng), g(rng));
        u.normalize();
        const Vec3d p(a * u[0], b * u[1], c * u[2]);
        const double h = std::sqrt(p[0] * p[0] / (a * a * a * a) + p[1] * p[1] / (b * b * b * b) +
                                   p[2] * p[2] / (c * c * c * c));
        const double K = 1.0 / (abc2 * h * h * h * h);
        const double H = (a * a + b * b + c * c - p.lengthSqr()) / (2.0 * abc2 * h * h * h);
        const Derivatives d = e.at(p);
        const CurvatureSample s = principalCurvatures(d, Polarity::LevelSet, analyticOptions());
        EXPECT_NEAR(s.k1 * s.k2, K, 1e-10 * K);
        EXPECT_NEAR(s.meanCurvature(), H, 1e-10 * H);
        EXPECT_GT(s.k2, 0.0);  // convex everywhere
        expectFrame(s);
        expectEigenpairs(d, Polarity::LevelSet, s);
    }
    // At the tip of the long axis the larger curvature a/c^2 runs along the short axis z.
    const CurvatureSample tip =
        principalCurvatures(e.at(Vec3d(a, 0, 0)), Polarity::LevelSet, analyticOptions());
    EXPECT_NEAR(tip.k1, a / (c * c), 1e-12);
    EXPECT_NEAR(tip.k2, a / (b * b), 1e-12);
    EXPECT_LT(axisAngleDeg(tip.e1, Vec3d(0, 0, 1)), 1e-6);
    EXPECT_LT(axisAngleDeg(tip.e2, Vec3d(0, 1, 0)), 1e-6);
}

TEST(Curvature, SaddleHasNegativeGaussianCurvature) {
    const Shape s = Shape::parse("saddle");  // hyperboloid of one sheet, axes 12, 12, 16
    const double a = s.axes[0], b = s.axes[1], c = s.axes[2], abc2 = a * a * b * b * c * c;
    for (int i = 0; i < 12; ++i) {
        for (int j = -3; j <= 3; ++j) {
            const double u = 2.0 * kPi * i / 12.0 + 0.05, v = 0.3 * j;
            const Vec3d p(a * std::cosh(v) * std::cos(u), b * std::cosh(v) * std::sin(u),
                          c * std::sinh(v));
            const double h =
                std::sqrt(p[0] * p[0] / (a * a * a * a) + p[1] * p[1] / (b * b * b * b) +
                          p[2] * p[2] / (c * c * c * c));
            const double K = -1.0 / (abc2 * h * h * h * h);
            const Derivatives d = s.at(p);
            const CurvatureSample k = principalCurvatures(d, Polarity::LevelSet, analyticOptions());
            EXPECT_LT(k.k1 * k.k2, 0.0);
            EXPECT_NEAR(k.k1 * k.k2, K, 1e-10 * std::abs(K));
            EXPECT_TRUE(k.hasDirections()) << k.flags;
            expectFrame(k);
            expectEigenpairs(d, Polarity::LevelSet, k);
        }
    }
    // On the waist: around it convex (1/a along y), along the axis concave (-a/c^2 along z).
    const CurvatureSample w =
        principalCurvatures(s.at(Vec3d(a, 0, 0)), Polarity::LevelSet, analyticOptions());
    EXPECT_NEAR(w.k1, 1.0 / a, 1e-12);
    EXPECT_NEAR(w.k2, -a / (c * c), 1e-12);
    EXPECT_LT(axisAngleDeg(w.e1, Vec3d(0, 1, 0)), 1e-6);
    EXPECT_LT(axisAngleDeg(w.e2, Vec3d(0, 0, 1)), 1e-6);
}

/// Analytic derivatives at a spread of points on every shape, for property checks.
std::vector<Derivatives> analyticSamples() {
    std::vector<Derivatives> out;
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> uni(-40.0, 40.0);
    for (const std::string& name : Shape::names()) {
        const Shape shape = Shape::parse(name);
        for (int i = 0; i < 40; ++i) out.push_back(shape.at(Vec3d(uni(rng), uni(rng), uni(rng))));
    }
    // Random symmetric Hessians with random gradients: no structure at all.
    std::normal_distribution<double> g;
    for (int i = 0; i < 200; ++i) {
        Derivatives d;
        d.value = g(rng);
        d.gradient = Vec3d(g(rng), g(rng), g(rng)) * std::exp(3.0 * g(rng));
        for (int r = 0; r < 3; ++r)
            for (int c = r; c < 3; ++c) d.hessian(r, c) = d.hessian(c, r) = g(rng);
        out.push_back(d);
    }
    // Gradients along and against the axes (the tangent basis has a seam at n = -z).
    for (const Vec3d& n : {Vec3d(0, 0, 1), Vec3d(0, 0, -1), Vec3d(1, 0, 0), Vec3d(0, -1, 0),
                           Vec3d(1e-9, 0, -1), Vec3d(0, 1e-12, -1)}) {
        Derivatives d;
        d.gradient = n;
        d.hessian = Mat3d(0.3, 0.1, 0.0, 0.1, -0.2, 0.05, 0.0, 0.05, 0.4);
        out.push_back(d);
    }
    return out;
}

TEST(Curvature, FramesAndEigenpairsEverywhere) {
    const CurvatureOptions o = analyticOptions();
    int withGradient = 0;
    for (const Derivatives& d : analyticSamples()) {
        for (Polarity pol : {Polarity::LevelSet, Polarity::Density}) {
            const CurvatureSample s = principalCurvatures(d, pol, o);
            ASSERT_TRUE(allFinite(s));
            expectFrame(s);
            expectConsistentFlags(s, o);
            if (!(s.flags & kNoGradient)) {
                ++withGradient;
                expectEigenpairs(d, pol, s);
                const CurvatureValues v = principalCurvatureValues(d, pol, o);
                // Same flags except where |k1 - k2| sits on the umbilic threshold.
                EXPECT_EQ(v.flags & ~kUmbilic, s.flags & ~kUmbilic);
            }
        }
    }
    EXPECT_GT(withGradient, 500);
}

// Density volumes are the level set's negative: same curvatures, same outward normal, e1 up
// to sign.
TEST(Curvature, BothPolaritiesAgree) {
    const CurvatureOptions o = analyticOptions();
    for (const Derivatives& d : analyticSamples()) {
        const CurvatureSample a = principalCurvatures(d, Polarity::LevelSet, o);
        const CurvatureSample b = principalCurvatures(negated(d), Polarity::Density, o);
        EXPECT_EQ(a.flags, b.flags);
        const double scale = 1e-12 * (1.0 + std::abs(a.k1));
        EXPECT_NEAR(a.k1, b.k1, scale);
        EXPECT_NEAR(a.k2, b.k2, scale);
        EXPECT_LT((a.normal - b.normal).length(), 1e-12);
        if (a.hasDirections()) {
            EXPECT_LT(axisAngleDeg(a.e1, b.e1), 1e-6);
            EXPECT_LT(axisAngleDeg(a.e2, b.e2), 1e-6);
        }
    }
    // And the sphere gives +1/r in both.
    Shape sphere;
    sphere.radius = 20.0;
    const Derivatives d = sphere.at(Vec3d(0, 20, 0));
    EXPECT_NEAR(principalCurvatures(negated(d), Polarity::Density, o).k1, 0.05, 1e-12);
    EXPECT_NEAR(principalCurvatures(d, Polarity::LevelSet, o).k1, 0.05, 1e-12);
    // The same field read with the wrong polarity flips the sign and the normal.
    const CurvatureSample wrong = principalCurvatures(d, Polarity::Density, o);
    EXPECT_NEAR(wrong.k1, -0.05, 1e-12);
    EXPECT_LT((wrong.normal - Vec3d(0, -1, 0)).length(), 1e-12);
}

TEST(Curvature, PlaneIsFlat) {
    const Shape plane = Shape::parse("plane");
    const CurvatureOptions o = analyticOptions();
    for (const Vec3d& p : {Vec3d(0, 0, 0), Vec3d(5, -3, 0.5), Vec3d(100, 2, -3)}) {
        const CurvatureSample s = principalCurvatures(plane.at(p), Polarity::LevelSet, o);
        EXPECT_TRUE(s.flags & kFlat) << s.flags;
        EXPECT_FALSE(s.flags & kNoGradient);
        EXPECT_FALSE(s.hasDirections());
        EXPECT_EQ(s.k1, 0.0);
        EXPECT_EQ(s.k2, 0.0);
        EXPECT_LT((s.normal - Vec3d(0, 0, 1)).length(), 1e-12);
        expectFrame(s);
        EXPECT_TRUE(principalCurvatureValues(plane.at(p), Polarity::LevelSet, o).flags & kFlat);
    }
    // A gently curved surface below the flat threshold is flat too, above it not.
    Shape big;
    big.radius = 2000.0;
    EXPECT_TRUE(principalCurvatures(big.at(Vec3d(2000, 0, 0)), Polarity::LevelSet, o).flags &
                kFlat);
    big.radius = 500.0;
    EXPECT_FALSE(principalCurvatures(big.at(Vec3d(500, 0, 0)), Polarity::LevelSet, o).flags &
                 kFlat);
}

TEST(Curvature, NoGradient) {
    Derivatives d;
    d.value = 3.0;
    d.hessian = Mat3d(1.0, 0.2, 0.0, 0.2, 2.0, 0.0, 0.0, 0.0, -1.0);
    for (Polarity pol : {Polarity::LevelSet, Polarity::Density}) {
        const CurvatureSample s = principalCurvatures(d, pol, CurvatureOptions());
        EXPECT_TRUE(s.flags & kNoGradient);
        EXPECT_FALSE(s.flags & kNonFinite);
        EXPECT_FALSE(s.hasDirections());
        EXPECT_TRUE(allFinite(s));
        expectFrame(s);
        EXPECT_TRUE(principalCurvatureValues(d, pol, CurvatureOptions()).flags & kNoGradient);
    }
    // Below the option's threshold counts as no gradient; above it does not.
    CurvatureOptions o;
    o.minGradient = 1e-3;
    d.gradient = Vec3d(0, 5e-4, 0);
    EXPECT_TRUE(principalCurvatures(d, Polarity::LevelSet, o).flags & kNoGradient);
    d.gradient = Vec3d(0, 2e-3, 0);
    EXPECT_FALSE(principalCurvatures(d, Polarity::LevelSet, o).flags & kNoGradient);
    // Denormal gradients still normalize cleanly or are refused, never NaN.
    d.gradient = Vec3d(1e-310, 0, 0);
    const CurvatureSample tiny = principalCurvatures(d, Polarity::LevelSet, CurvatureOptions());
    EXPECT_TRUE(allFinite(tiny));
}

TEST(Curvature, NonFiniteInputGivesFiniteOutput) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const double inf = std::numeric_limits<double>::infinity();
    Shape sphere;
    const Derivatives good = sphere.at(Vec3d(20, 0, 0));
    std::vector<Derivatives> bad;
    for (double x : {nan, inf, -inf}) {
        Derivatives d = good;
        d.value = x;
        bad.push_back(d);
        d = good;
        d.gradient[1] = x;
        bad.push_back(d);
        d = good;
        d.hessian(0, 2) = x;
        d.hessian(2, 0) = x;
        bad.push_back(d);
        d = good;
        d.hessian(1, 1) = x;
        bad.push_back(d);
    }
    for (const Derivatives& d : bad) {
        for (Polarity pol : {Polarity::LevelSet, Polarity::Density}) {
            const CurvatureSample s = principalCurvatures(d, pol, analyticOptions());
            EXPECT_TRUE(s.flags & kNonFinite) << s.flags;
            EXPECT_FALSE(s.hasDirections());
            EXPECT_TRUE(allFinite(s));
            expectFrame(s);
            const CurvatureValues v = principalCurvatureValues(d, pol, analyticOptions());
            EXPECT_TRUE(v.flags & kNonFinite);
            EXPECT_TRUE(std::isfinite(v.k1) && std::isfinite(v.k2));
        }
    }
}

// Multiplying the field by any constant changes nothing: curvature is geometry.
TEST(Curvature, ValueScaleInvariance) {
    const CurvatureOptions o = analyticOptions();
    for (const Derivatives& d : analyticSamples()) {
        const CurvatureSample ref = principalCurvatures(d, Polarity::LevelSet, o);
        for (double scale : {1e30, 1e-30, 255.0, 1.0 / 255.0}) {
            const CurvatureSample s = principalCurvatures(scaled(d, scale), Polarity::LevelSet, o);
            EXPECT_EQ(s.flags, ref.flags) << scale;
            EXPECT_NEAR(s.k1, ref.k1, 1e-12 * (1.0 + std::abs(ref.k1))) << scale;
            EXPECT_NEAR(s.k2, ref.k2, 1e-12 * (1.0 + std::abs(ref.k1))) << scale;
            EXPECT_LT((s.normal - ref.normal).length(), 1e-12) << scale;
            if (ref.hasDirections()) {
                EXPECT_LT(axisAngleDeg(s.e1, ref.e1), 1e-6) << scale;
            }
            const CurvatureValues v =
                principalCurvatureValues(scaled(d, scale), Polarity::LevelSet, o);
            EXPECT_EQ(v.flags & ~kUmbilic, ref.flags & ~kUmbilic) << scale;
        }
    }
}

TEST(Curvature, OptionsForGrid) {
    initialize();
    openvdb::math::Mat4d m = openvdb::math::Mat4d::identity();
    m.preScale(Vec3d(0.5, 0.5, 2.0));
    auto grid = openvdb::FloatGrid::create(0.0f);
    grid->setTransform(openvdb::math::Transform::createLinearTransform(m));
    grid->tree().setValue(Coord(1, 2, 3), 200.0f);
    grid->tree().setValue(Coord(1, 2, 4), -55.0f);
    const CurvatureOptions o = CurvatureOptions::forGrid(*grid);
    EXPECT_NEAR(o.minGradient, 1e-6 * 255.0 / 0.5, 1e-12);
    EXPECT_NEAR(o.flatCurvature, 1e-3 / 0.5, 1e-12);
    EXPECT_NEAR(o.umbilicTolerance, 0.02, 0.0);
    // An empty grid still gives positive, finite thresholds.
    const CurvatureOptions e = CurvatureOptions::forGrid(*openvdb::FloatGrid::create(0.0f));
    EXPECT_TRUE(std::isfinite(e.minGradient) && e.minGradient > 0.0);
    EXPECT_TRUE(std::isfinite(e.flatCurvature) && e.flatCurvature > 0.0);
}

// ---------------------------------------------------------------------------------------
// Sampled grids through probePoints

struct Accuracy {
    double meanK1 = 0, maxK1 = 0;  ///< |k1 - truth| / |truth k1|
    double meanK2 = 0, maxK2 = 0;  ///< |k2 - truth| / |truth k1|
    double meanE1 = 0, maxE1 = 0;  ///< degrees, over points with directions on both sides
    int directions = 0, count = 0;
};

/// Probes @a points and compares against the analytic shape's curvature at each point.
Accuracy measure(const Volume& v, const KernelSpec& k, const Shape& shape,
                 const std::vector<Vec3d>& points, const std::string& label) {
    const std::vector<ProbeResult> results = probePoints(v, k, points);
    Accuracy a;
    a.count = static_cast<int>(points.size());
    int withDir = 0;
    for (size_t i = 0; i < points.size(); ++i) {
        const CurvatureSample truth =
            principalCurvatures(shape.at(points[i]), Polarity::LevelSet, CurvatureOptions());
        const CurvatureSample& s = results[i].curvature;
        EXPECT_TRUE(allFinite(s));
        EXPECT_FALSE(s.flags & (kNoGradient | kNonFinite)) << points[i];
        const double e1 = std::abs(s.k1 - truth.k1) / std::abs(truth.k1);
        const double e2 = std::abs(s.k2 - truth.k2) / std::abs(truth.k1);
        a.meanK1 += e1;
        a.meanK2 += e2;
        a.maxK1 = std::max(a.maxK1, e1);
        a.maxK2 = std::max(a.maxK2, e2);
        if (s.hasDirections() && truth.hasDirections()) {
            const double ang = axisAngleDeg(s.e1, truth.e1);
            a.meanE1 += ang;
            a.maxE1 = std::max(a.maxE1, ang);
            ++withDir;
        }
        // The reconstructed normal follows the shape's.
        EXPECT_LT(axisAngleDeg(s.normal, truth.normal), 10.0) << points[i];
        EXPECT_GT(s.normal.dot(truth.normal), 0.0) << points[i];
    }
    a.meanK1 /= a.count;
    a.meanK2 /= a.count;
    a.meanE1 /= std::max(1, withDir);
    a.directions = withDir;
    report(label + " mean |dk1|/k1", a.meanK1);
    report(label + " max  |dk1|/k1", a.maxK1);
    report(label + " mean |dk2|/k1", a.meanK2);
    report(label + " max  |dk2|/k1", a.maxK2);
    report(label + " mean e1 deg", a.meanE1);
    report(label + " max  e1 deg", a.maxE1);
    report(label + " with directions", withDir);
    return a;
}

/// Random points on the torus, offset along the normal by up to @a offset world units.
std::vector<Vec3d> torusPoints(const Shape& t, int n, double offset, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> ang(0.0, 2.0 * kPi), off(-offset, offset);
    std::vector<Vec3d> pts;
    for (int i = 0; i < n; ++i) {
        pts.push_back(t.center + torusPoint(t.major, t.minor, ang(rng), ang(rng), off(rng)).p);
    }
    return pts;
}

/// Random points on a sphere, offset radially by up to @a offset.
std::vector<Vec3d> spherePoints(const Shape& s, int n, double offset, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> g;
    std::uniform_real_distribution<double> off(-offset, offset);
    std::vector<Vec3d> pts;
    for (int i = 0; i < n; ++i) {
        Vec3d d(g(rng), g(rng), g(rng));
        d.normalize();
        pts.push_back(s.center + d * (s.radius + off(rng)));
    }
    return pts;
}

Shape torusShape() {
    Shape t;
    t.kind = ShapeKind::Torus;
    t.major = 30.0;
    t.minor = 12.0;
    return t;
}

/// The torus volumes are built once and shared by the tests below.
const Volume& torusLevelSet() {
    static const Volume v{makeLevelSet(torusShape()), "torus", Polarity::LevelSet};
    return v;
}
const Volume& torusDensity8() {
    static const Volume v{makeDensity8(torusShape()), "torus", Polarity::Density};
    return v;
}

// The brief's bar is 2% mean k1 error and 2 degrees mean e1 error; measured: mean 0.05%,
// max 0.27%, e1 mean 0.02 deg, max 0.04 deg (points within 0.5 voxel of the surface).
TEST(CurvatureSampled, TorusLevelSetBSpline) {
    const Shape torus = torusShape();
    const Accuracy a = measure(torusLevelSet(), KernelSpec::parse("bspline"), torus,
                               torusPoints(torus, 400, 0.5, 7), "torus levelset bspline");
    EXPECT_LT(a.meanK1, 0.002);
    EXPECT_LT(a.maxK1, 0.01);
    EXPECT_LT(a.meanK2, 0.001);
    EXPECT_LT(a.meanE1, 0.1);
    EXPECT_LT(a.maxE1, 0.2);
    EXPECT_EQ(a.directions, 400);
}

// Measured: mean 0.65%, max 2.8%, k2 mean 0.55% of k1, e1 mean 0.19 deg, max 0.77 deg.
TEST(CurvatureSampled, TorusDensity8Gauss1) {
    const Shape torus = torusShape();
    const Accuracy a = measure(torusDensity8(), KernelSpec::parse("gauss:1"), torus,
                               torusPoints(torus, 400, 0.5, 8), "torus density8 gauss:1");
    EXPECT_LT(a.meanK1, 0.02);
    EXPECT_LT(a.maxK1, 0.08);
    EXPECT_LT(a.meanK2, 0.015);
    EXPECT_LT(a.meanE1, 0.6);
    EXPECT_LT(a.maxE1, 2.5);
    EXPECT_EQ(a.directions, 400);
}

// Every kernel on both forms of the torus, with bounds ~3x the measured means (in the
// comments: mean k1 error / mean e1 degrees). Catmull-Rom's second derivative is only first
// order (C1 kernel), so it is ~40x worse than the B-spline on level sets; the interpolating
// kernels follow 8-bit quantization and are not bounded on density data beyond finiteness.
TEST(CurvatureSampled, TorusAllKernels) {
    struct Bound {
        const char* kernel;
        bool density;
        double meanK1, meanE1;
    };
    const Bound bounds[] = {
        {"central", false, 0.004, 0.15},    // 0.0011 / 0.039
        {"bspline", false, 0.002, 0.08},    // 0.0005 / 0.021
        {"catmull-rom", false, 0.07, 1.0},  // 0.0237 / 0.32
        {"gauss:0.8", false, 0.003, 0.15},  // 0.0008 / 0.041
        {"gauss:1.5", false, 0.013, 0.5},   // 0.0043 / 0.154
        {"bspline-qi", false, 0.004, 0.1},  // 0.0012 / 0.027
        {"bspline", true, 0.15, 3.6},       // 0.051 / 1.2
        {"gauss:0.8", true, 0.035, 1.0},    // 0.011 / 0.35
        {"gauss:1.5", true, 0.013, 0.5},    // 0.0042 / 0.17
        {"central", true, 1e9, 90.0},       // 0.22 / 5.2: finite output only
        {"catmull-rom", true, 1e9, 90.0},   // 0.84 / 23: finite output only
    };
    const Shape torus = torusShape();
    const std::vector<Vec3d> pts = torusPoints(torus, 200, 0.5, 10);
    for (const Bound& b : bounds) {
        KernelSpec k;
        try {
            k = KernelSpec::parse(b.kernel);
        } catch (const Error&) {
            continue;  // an optional kernel this build does not have
        }
        const std::string label =
            std::string(b.density ? "torus density8 " : "torus levelset ") + b.kernel;
        SCOPED_TRACE(label);
        const Accuracy a =
            measure(b.density ? torusDensity8() : torusLevelSet(), k, torus, pts, label);
        EXPECT_LT(a.meanK1, b.meanK1);
        EXPECT_LT(a.meanE1, b.meanE1);
    }
}

TEST(CurvatureSampled, CylinderLevelSet) {
    const Shape cyl = Shape::parse("cylinder");
    const Volume v{makeLevelSet(cyl), "cylinder", Polarity::LevelSet};
    std::vector<Vec3d> pts;
    for (int i = 0; i < 60; ++i) {
        const double phi = 0.37 * i, rho = cyl.radius + 0.4 * std::sin(1.7 * i);
        pts.emplace_back(rho * std::cos(phi), rho * std::sin(phi), -8.0 + 0.27 * i);
    }
    double worstK = 0.0, worstE = 0.0;
    for (const ProbeResult& p : probePoints(v, KernelSpec::parse("bspline"), pts)) {
        const CurvatureSample& s = p.curvature;
        const double rho = std::hypot(p.position[0], p.position[1]);
        ASSERT_TRUE(s.hasDirections()) << s.flags;
        worstK = std::max({worstK, std::abs(s.k1 * rho - 1.0), std::abs(s.k2 * rho)});
        worstE = std::max(worstE, axisAngleDeg(s.e1, Vec3d(-p.position[1], p.position[0], 0.0)));
        EXPECT_LT(axisAngleDeg(s.e2, Vec3d(0, 0, 1)), 1.0);
    }
    report("cylinder levelset bspline worst |dk|*r", worstK);
    report("cylinder levelset bspline worst e1 deg", worstE);
    EXPECT_LT(worstK, 0.005);  // measured 0.0006
    EXPECT_LT(worstE, 0.1);
}

TEST(CurvatureSampled, AnisotropicSphere) {
    Shape sphere;
    sphere.radius = 20.0;
    ShapeGridOptions o;
    o.voxelSize = Vec3d(1.0, 1.0, 2.0);
    o.halfWidth = 6.0;  // the B-spline reads 2 voxels (4 world units) along z
    const Volume v{makeLevelSet(sphere, o), "sphere", Polarity::LevelSet};
    const std::vector<ProbeResult> r =
        probePoints(v, KernelSpec::parse("bspline"), spherePoints(sphere, 300, 0.5, 3));
    double meanErr = 0.0, maxErr = 0.0;
    for (const ProbeResult& p : r) {
        const double truth = 1.0 / (p.position - sphere.center).length();
        for (double k : {p.curvature.k1, p.curvature.k2}) {
            const double e = std::abs(k - truth) / truth;
            meanErr += e / (2.0 * static_cast<double>(r.size()));
            maxErr = std::max(maxErr, e);
        }
        EXPECT_FALSE(p.curvature.flags & (kNoGradient | kNonFinite));
        EXPECT_TRUE(allFinite(p.curvature));
    }
    report("aniso sphere mean |dk|/k", meanErr);
    report("aniso sphere max |dk|/k", maxErr);
    // Measured: mean 0.12%, max 0.38%. (With the default 3-voxel band the z taps reach the
    // clamped background near the poles: mean 0.6%, max 12%.)
    EXPECT_LT(meanErr, 0.004);
    EXPECT_LT(maxErr, 0.012);
}

TEST(CurvatureSampled, FarFromOriginSameAsNear) {
    Shape nearS, farS;
    nearS.radius = farS.radius = 20.0;
    farS.center = Vec3d(1e5, -1e5, 1e5);
    const Volume vn{makeLevelSet(nearS), "near", Polarity::LevelSet};
    const Volume vf{makeLevelSet(farS), "far", Polarity::LevelSet};
    const std::vector<Vec3d> pts = spherePoints(nearS, 200, 0.7, 4);
    std::vector<Vec3d> farPts;
    for (const Vec3d& p : pts) farPts.push_back(p + farS.center);
    for (const char* name : {"bspline", "catmull-rom", "gauss:1"}) {
        const KernelSpec k = KernelSpec::parse(name);
        const auto a = probePoints(vn, k, pts);
        const auto b = probePoints(vf, k, farPts);
        double worst = 0.0;
        for (size_t i = 0; i < pts.size(); ++i) {
            EXPECT_EQ(a[i].curvature.flags, b[i].curvature.flags) << name;
            worst = std::max({worst, std::abs(a[i].curvature.k1 - b[i].curvature.k1) * 20.0,
                              std::abs(a[i].curvature.k2 - b[i].curvature.k2) * 20.0,
                              (a[i].curvature.normal - b[i].curvature.normal).length()});
            if (a[i].curvature.hasDirections()) {
                worst = std::max(worst,
                                 axisAngleDeg(a[i].curvature.e1, b[i].curvature.e1) * kPi / 180.0);
            }
        }
        report(std::string("far vs near sphere ") + name, worst);
        EXPECT_LT(worst, 1e-6) << name;
    }
}

/// Deterministic noise in [-1, 1] from a voxel coordinate.
double hashNoise(const Coord& c) {
    std::uint64_t h = 1469598103934665603ull;
    for (int i = 0; i < 3; ++i) {
        h ^= static_cast<std::uint64_t>(static_cast<std::uint32_t>(c[i]));
        h *= 1099511628211ull;
        h ^= h >> 29;
    }
    h *= 0x9E3779B97F4A7C15ull;
    return static_cast<double>(h >> 11) / static_cast<double>(1ull << 52) * 2.0 - 1.0;
}

TEST(CurvatureSampled, NoisyDensity) {
    Shape sphere;
    sphere.radius = 16.0;
    auto grid = makeDensity8(sphere);
    // Uniform noise of +-10 (deviation 5.8) on every active voxel, against an edge step of
    // ~100 per voxel.
    for (auto leaf = grid->tree().beginLeaf(); leaf; ++leaf) {
        for (auto it = leaf->beginValueOn(); it; ++it) {
            it.setValue(static_cast<float>(std::round(*it + 10.0 * hashNoise(it.getCoord()))));
        }
    }
    const Volume v{grid, "noisy", Polarity::Density};
    std::vector<Vec3d> pts = spherePoints(sphere, 200, 0.5, 5);
    const size_t onSurface = pts.size();
    std::mt19937 rng(6);
    std::uniform_real_distribution<double> inBox(-22.0, 22.0);
    for (int i = 0; i < 200; ++i) pts.emplace_back(inBox(rng), inBox(rng), inBox(rng));
    const size_t outsideFrom = pts.size();
    for (int i = 0; i < 20; ++i) pts.emplace_back(60.0 + i, -70.0, 55.0 + 0.5 * i);  // no data
    const CurvatureOptions o = CurvatureOptions::forGrid(*grid);
    for (const char* name : {"gauss:1", "gauss:2", "bspline", "catmull-rom", "central"}) {
        const auto r = probePoints(v, KernelSpec::parse(name), pts);
        std::vector<double> err;
        for (size_t i = 0; i < r.size(); ++i) {
            const CurvatureSample& s = r[i].curvature;
            ASSERT_TRUE(allFinite(s)) << name << " " << pts[i];
            ASSERT_TRUE(std::isfinite(r[i].value) && std::isfinite(r[i].gradient.length()));
            expectFrame(s, 1e-9);
            expectConsistentFlags(s, o);
            if (i >= outsideFrom) {
                EXPECT_TRUE(s.flags & kNoGradient) << name << " " << pts[i];
            }
            if (i < onSurface) err.push_back(std::abs(s.meanCurvature() - 1.0 / 16.0) * 16.0);
        }
        std::nth_element(err.begin(), err.begin() + err.size() / 2, err.end());
        report(std::string("noisy sphere median |dH|/H ") + name, err[err.size() / 2]);
        // Smoothing kernels still find the sphere's mean curvature on the surface (measured
        // medians: gauss:2 3.3%, gauss:1 21%; bspline 98%, central 160%, catmull-rom 365%).
        if (std::string(name) == "gauss:2") {
            EXPECT_LT(err[err.size() / 2], 0.1);
        }
        if (std::string(name) == "gauss:1") {
            EXPECT_LT(err[err.size() / 2], 0.5);
        }
    }
}

/// Points on a sphere of radius 20 with one, two or three integer coordinates, each paired
/// with a point 1e-9 below (so floor() picks the other cell).
std::vector<Vec3d> voxelPlanePoints() {
    return {Vec3d(20, 0, 0), Vec3d(12, 16, 0.5), Vec3d(14.142, 14.142, 0), Vec3d(0.3, -19.99775, 0),
            Vec3d(-11.7, 0, 16.2218)};
}

double largestJump(const Volume& v, const KernelSpec& k) {
    std::vector<Vec3d> pts;
    for (const Vec3d& p : voxelPlanePoints()) {
        pts.push_back(p);
        pts.push_back(p - Vec3d(1e-9));
    }
    const auto r = probePoints(v, k, pts);
    double worst = 0.0;
    for (size_t i = 0; i < r.size(); i += 2) {
        worst = std::max({worst, std::abs(r[i].curvature.k1 - r[i + 1].curvature.k1) * 20.0,
                          std::abs(r[i].curvature.k2 - r[i + 1].curvature.k2) * 20.0});
    }
    return worst;
}

// Curvature is continuous across voxel planes for the C2 kernels: a sample exactly on one and
// a sample 1e-9 below it agree. The Gaussian's window makes taps enter and leave with zero
// weight (regression: cut without a window it jumped by 0.4% of k for gauss:1). Measured
// jumps: 7e-11 for all of these.
TEST(CurvatureSampled, ContinuousAcrossVoxelPlanes) {
    Shape sphere;
    sphere.radius = 20.0;
    const Volume v{makeLevelSet(sphere), "sphere", Polarity::LevelSet};
    for (const KernelSpec& k : {KernelSpec::parse("bspline"), KernelSpec::parse("central"),
                                KernelSpec::parse("gauss:1"), KernelSpec::parse("gauss:1.5")}) {
        const double jump = largestJump(v, k);
        report("jump across voxel planes (relative to 1/r) " + k.name(), jump);
        EXPECT_LT(jump, 1e-6) << k.name();
    }
}

// Catmull-Rom is only C1, so curvature jumps across voxel planes; a sample on a plane is the
// limit from the right (regression: it was once neither limit, k1 = 0.0999 instead of 0.05
// at (20, 0, 0) on this sphere).
TEST(CurvatureSampled, CatmullRomOnVoxelPlanesIsTheRightLimit) {
    Shape sphere;
    sphere.radius = 20.0;
    const Volume v{makeLevelSet(sphere), "sphere", Polarity::LevelSet};
    std::vector<Vec3d> pts;
    for (const Vec3d& p : voxelPlanePoints()) {
        pts.push_back(p);
        pts.push_back(p + Vec3d(1e-9));
    }
    const auto r = probePoints(v, KernelSpec::parse("catmull-rom"), pts);
    for (size_t i = 0; i < r.size(); i += 2) {
        EXPECT_NEAR(r[i].curvature.k1, r[i + 1].curvature.k1, 1e-6) << r[i].position;
    }
    for (const ProbeResult& p :
         probePoints(v, KernelSpec::parse("catmull-rom"), voxelPlanePoints())) {
        EXPECT_NEAR(p.curvature.k1, 0.05, 0.005) << p.position;
    }
}

/// A level-set sphere of radius 12 with one voxel on its surface set to @a bad.
Volume sphereWithBadVoxel(float bad) {
    Shape sphere;
    sphere.radius = 12.0;
    auto grid = makeLevelSet(sphere);
    grid->tree().setValue(Coord(12, 0, 0), bad);
    return Volume{grid, "bad", Polarity::LevelSet};
}

// Grids with NaN or Inf voxels (as a raw file could hold before loadVolume masks them):
// samples that touch them are flagged, and no output is NaN or Inf.
TEST(CurvatureSampled, NonFiniteVoxelsGiveFlagsNotNaN) {
    const std::vector<Vec3d> pts = {Vec3d(12.2, 0.1, 0.3), Vec3d(11.6, -0.4, 0.2),
                                    Vec3d(0, 0, 12.0), Vec3d(-12.0, 0.5, 0)};
    for (float bad :
         {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
          -std::numeric_limits<float>::infinity()}) {
        const Volume v = sphereWithBadVoxel(bad);
        for (const char* name : {"bspline", "gauss:1", "central", "catmull-rom"}) {
            const auto r = probePoints(v, KernelSpec::parse(name), pts);
            for (const ProbeResult& p : r) {
                EXPECT_TRUE(allFinite(p.curvature)) << name << " " << bad;
                EXPECT_TRUE(std::isfinite(p.value)) << name << " " << bad;
                EXPECT_TRUE(std::isfinite(p.gradient.length())) << name << " " << bad;
                expectFrame(p.curvature, 1e-9);
            }
            EXPECT_TRUE(r[0].curvature.flags & kNonFinite) << name << " " << bad;
            EXPECT_TRUE(r[1].curvature.flags & kNonFinite) << name << " " << bad;
            EXPECT_FALSE(r[2].curvature.flags & kNonFinite) << name << " " << bad;
            EXPECT_FALSE(r[3].curvature.flags & kNonFinite) << name << " " << bad;
        }
    }
}

// Away from a NaN or -Inf voxel the rest of the volume keeps its curvature.
TEST(CurvatureSampled, NonFiniteVoxelIsLocal) {
    for (float bad :
         {std::numeric_limits<float>::quiet_NaN(), -std::numeric_limits<float>::infinity()}) {
        const Volume v = sphereWithBadVoxel(bad);
        const auto r =
            probePoints(v, KernelSpec::parse("bspline"), {Vec3d(0, 0, 12.0), Vec3d(-12.0, 0.5, 0)});
        for (const ProbeResult& p : r) {
            EXPECT_TRUE(p.curvature.hasDirections() || (p.curvature.flags & kUmbilic))
                << p.curvature.flags;
            EXPECT_NEAR(p.curvature.k1, 1.0 / 12.0, 0.005) << bad;
        }
    }
}

// LIBRARY BUG (reported, not fixed here): one +Inf voxel anywhere makes
// CurvatureOptions::forGrid() return minGradient = +inf (range = hi - lo = inf, and the
// fallback max(|hi|, 1e-300) is inf too), so probePoints flags every point of the volume
// kNoGradient with k1 = k2 = 0. NaN voxels (skipped by minMax) and -Inf voxels (the fallback
// uses |hi|) do not trigger it.
TEST(CurvatureSampled, PlusInfVoxelIsLocal) {
    const Volume v = sphereWithBadVoxel(std::numeric_limits<float>::infinity());
    const CurvatureOptions o = CurvatureOptions::forGrid(*v.grid);
    EXPECT_TRUE(std::isfinite(o.minGradient)) << o.minGradient;
    const auto r =
        probePoints(v, KernelSpec::parse("bspline"), {Vec3d(0, 0, 12.0), Vec3d(-12.0, 0.5, 0)});
    for (const ProbeResult& p : r) {
        EXPECT_FALSE(p.curvature.flags & kNoGradient) << p.curvature.flags;
        EXPECT_NEAR(p.curvature.k1, 1.0 / 12.0, 0.005);
    }
}

TEST(CurvatureSampled, ConstantVolumeAndSphereCentreHaveNoGradient) {
    initialize();
    for (float background : {0.0f, 7.0f}) {
        auto grid = openvdb::FloatGrid::create(background);
        grid->tree().fill(openvdb::CoordBBox(Coord(-8), Coord(23)), 7.0f, true);
        grid->tree().voxelizeActiveTiles();
        for (Polarity pol : {Polarity::LevelSet, Polarity::Density}) {
            const Volume v{grid, "constant", pol};
            const std::vector<Vec3d> pts = {Vec3d(0.3, 0.7, 5.1), Vec3d(10, 10, 10),
                                            Vec3d(2.5, -1.25, 7.75)};
            for (const char* name : {"bspline", "catmull-rom", "central", "gauss:1.5"}) {
                for (const ProbeResult& p : probePoints(v, KernelSpec::parse(name), pts)) {
                    EXPECT_TRUE(p.curvature.flags & kNoGradient) << name << " " << p.position;
                    EXPECT_TRUE(allFinite(p.curvature));
                    EXPECT_NEAR(p.value, 7.0, 1e-5) << name;
                }
            }
        }
    }
    Shape sphere;
    sphere.radius = 20.0;
    sphere.center = Vec3d(1.0, 2.0, 3.0);
    const Volume ls{makeLevelSet(sphere), "ls", Polarity::LevelSet};
    const Volume dens{makeDensity8(sphere), "dens", Polarity::Density};
    for (const Volume* v : {&ls, &dens}) {
        for (const char* name : {"bspline", "catmull-rom", "central", "gauss:1"}) {
            const auto r = probePoints(*v, KernelSpec::parse(name),
                                       {sphere.center, sphere.center + Vec3d(0.3, -0.2, 0.1)});
            for (const ProbeResult& p : r) {
                EXPECT_TRUE(p.curvature.flags & kNoGradient) << v->name << " " << name;
                EXPECT_TRUE(allFinite(p.curvature));
            }
        }
    }
}

TEST(CurvatureSampled, ThinSheet) {
    Shape sheet = Shape::parse("sheet");
    sheet.thickness = 0.5;  // one voxel thick
    for (bool density : {false, true}) {
        const Volume v = density ? Volume{makeDensity8(sheet), "sheet", Polarity::Density}
                                 : Volume{makeLevelSet(sheet), "sheet", Polarity::LevelSet};
        const CurvatureOptions o = CurvatureOptions::forGrid(*v.grid);
        std::vector<Vec3d> pts;
        for (double x = -9.5; x <= 9.5; x += 2.37)
            for (double z = -2.0; z <= 2.0; z += 0.25) pts.emplace_back(x, 0.3 * x + 0.1, z);
        for (const char* name : {"bspline", "catmull-rom", "central", "gauss:1"}) {
            const auto r = probePoints(v, KernelSpec::parse(name), pts);
            for (const ProbeResult& p : r) {
                const CurvatureSample& s = p.curvature;
                ASSERT_TRUE(allFinite(s)) << name;
                expectFrame(s, 1e-9);
                expectConsistentFlags(s, o);
                const double z = p.position[2];
                if (z == 0.0) {
                    // The sheet's middle: symmetric stencils see no gradient. (Gaussian point
                    // samples use 2r taps, one short on the + side, so they see a tiny one.)
                    if (KernelSpec::parse(name).type != KernelType::Gaussian) {
                        EXPECT_TRUE(s.flags & kNoGradient)
                            << v.name << " " << name << " " << p.position;
                    }
                } else if (!(s.flags & kNoGradient)) {
                    // Off the middle: a flat surface with the normal away from the sheet.
                    EXPECT_TRUE(s.flags & kFlat) << name << " " << p.position << " k1=" << s.k1;
                    EXPECT_NEAR(std::abs(s.normal[2]), 1.0, 1e-9);
                    EXPECT_GT(s.normal[2] * z, 0.0) << name << " " << p.position;
                }
            }
        }
    }
}

TEST(CurvatureSampled, DefaultKernelChoice) {
    const Shape torus = torusShape();
    const Volume& ls = torusLevelSet();
    const KernelSpec kl = defaultKernel(ls);
    EXPECT_NE(kl.type, KernelType::Gaussian) << kl.name();
    EXPECT_NE(kl.type, KernelType::Central) << kl.name();
    const KernelSpec kd = defaultKernel(torusDensity8());
    EXPECT_EQ(kd.type, KernelType::Gaussian) << kd.name();
    EXPECT_GE(kd.sigma, 0.8);
    // Smooth float density (the 8-bit profile without rounding): an accurate kernel again.
    Shape ball;
    ball.radius = 10.0;
    auto smooth = openvdb::FloatGrid::create(0.0f);
    {
        auto acc = smooth->getAccessor();
        const openvdb::CoordBBox box(Coord(-16), Coord(16));
        for (auto it = box.begin(); it; ++it) {
            const double phi = ball.at((*it).asVec3d()).value;
            const double f = 0.9 * 0.5 * std::erfc(phi / std::sqrt(2.0));
            if (f > 1e-7) acc.setValue(*it, static_cast<float>(f));
        }
    }
    smooth->setGridClass(openvdb::GRID_FOG_VOLUME);
    const Volume sd{smooth, "smooth", Polarity::Density};
    EXPECT_NE(defaultKernel(sd).type, KernelType::Gaussian) << defaultKernel(sd).name();
    // The chosen kernels meet the accuracy the sampled tests above ask for.
    const Accuracy a =
        measure(ls, kl, torus, torusPoints(torus, 100, 0.3, 9), "torus default " + kl.name());
    EXPECT_LT(a.meanK1, 0.02);
    const Accuracy b = measure(torusDensity8(), kd, torus, torusPoints(torus, 100, 0.3, 9),
                               "torus density8 default " + kd.name());
    EXPECT_LT(b.meanK1, 0.03);
}

}  // namespace
}  // namespace vdbhatch

namespace vdbhatch {
namespace {

/// @a p moved onto the reconstructed iso-surface by Newton steps along the gradient.
openvdb::Vec3d ontoSurface(DerivativeSampler& s, openvdb::Vec3d p, double iso) {
    for (int i = 0; i < 6; ++i) {
        const Derivatives d = s.atWorld(p);
        const double g2 = d.gradient.lengthSqr();
        if (!(g2 > 0.0)) break;
        p -= (d.value - iso) / g2 * d.gradient;
    }
    return p;
}

// dk1/ds along e1 from the third derivatives equals the finite difference of k1 between two
// surface points a small step either side along e1, on a level set and on 8-bit density (the
// other polarity): the formula and its sign conventions. A wrong sign or a missing term is
// off by the whole value.
TEST(CurvatureSampled, ChangeOfK1AlongE1IsTheDifferenceQuotient) {
    Shape e;
    e.kind = ShapeKind::Ellipsoid;
    e.axes = Vec3d(26.0, 18.0, 12.0);
    struct Case {
        Volume volume;
        KernelSpec kernel;
        double iso;
    };
    const Case cases[] = {
        {{makeLevelSet(e, {Vec3d(1.0), 5.0}), "ellipsoid", Polarity::LevelSet},
         KernelSpec::parse("bspline"),
         0.0},
        {{makeDensity8(e), "ellipsoid", Polarity::Density}, KernelSpec::parse("gauss:1"), 127.5},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(polarityName(c.volume.polarity));
        DerivativeSampler s(*c.volume.grid, c.kernel);
        const CurvatureOptions options = CurvatureOptions::forGrid(*c.volume.grid);
        std::mt19937 rng(5u);
        std::normal_distribution<double> normal;
        double worst = 0.0, sum = 0.0, scale = 0.0;
        int compared = 0;
        for (int n = 0; n < 200 && compared < 60; ++n) {
            Vec3d dir(normal(rng), normal(rng), normal(rng));
            dir.normalize();
            const Vec3d p =
                ontoSurface(s, Vec3d(dir[0] * 26.0, dir[1] * 18.0, dir[2] * 12.0), c.iso);
            const CurvatureSample k = principalCurvatures(s.atWorld(p), c.volume.polarity, options);
            if (!k.hasDirections() || std::abs(k.k1) - std::abs(k.k2) < 0.2 * std::abs(k.k1))
                continue;
            const double change = curvatureChangeAlongE1(s.thirdAtWorld(p), k, c.volume.polarity);
            const double h = 0.05;
            const Vec3d a = ontoSurface(s, p - h * k.e1, c.iso),
                        b = ontoSurface(s, p + h * k.e1, c.iso);
            const double ka = principalCurvatures(s.atWorld(a), c.volume.polarity, options).k1;
            const double kb = principalCurvatures(s.atWorld(b), c.volume.polarity, options).k1;
            const double quotient = (kb - ka) / (b - a).length();
            worst = std::max(worst, std::abs(change - quotient));
            sum += std::abs(change - quotient);
            scale = std::max(scale, std::abs(quotient));
            ++compared;
        }
        ASSERT_GE(compared, 40);
        report("dk1/ds worst difference over largest", worst / scale);
        report("dk1/ds mean difference over largest", sum / compared / scale);
        EXPECT_GT(scale, 1e-4);  // the ellipsoid's curvature does change
        // The cubics' third derivatives jump at voxel planes, and a quotient across one sees
        // their mean: measured worst 3.9% (B-spline) and 1.7% (Gaussian) of the largest.
        EXPECT_LT(worst, 0.08 * scale);
        EXPECT_LT(sum / compared, 0.01 * scale);
    }
}

}  // namespace
}  // namespace vdbhatch
