// Reconstruction kernels: moment conditions of the per-axis weights at many fractional
// offsets, interpolation, and the names of `--kernel`.
#include <gtest/gtest.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/geometry/Kernel.h>

#include <cmath>
#include <string>
#include <vector>

#include "TestUtil.h"

namespace vdbhatch {
namespace {

using test::allKernels;

/// The weights of one axis for a sample at x = 7 + t, laid out as DerivativeSampler lays
/// them out: taps from floor(x) - taps/2 + 1 to floor(x) + taps/2, u_j = x - tap_j.
struct Weights {
    std::vector<double> tap, w0, w1, w2;
    double x = 0.0;
};

Weights weightsAt(const KernelSpec& k, double t) {
    Weights w;
    const int n = k.taps();
    w.x = 7.0 + t;
    const int first = static_cast<int>(std::floor(w.x)) - n / 2 + 1;
    std::vector<double> u(n);
    w.tap.resize(n);
    w.w0.resize(n);
    w.w1.resize(n);
    w.w2.resize(n);
    for (int j = 0; j < n; ++j) {
        w.tap[j] = first + j;
        u[j] = w.x - w.tap[j];
    }
    kernelWeights(k, u.data(), n, w.w0.data(), w.w1.data(), w.w2.data());
    return w;
}

/// sum_j w_j (tap_j - x)^p
double moment(const Weights& w, const std::vector<double>& weights, int p) {
    double m = 0.0;
    for (size_t j = 0; j < weights.size(); ++j) m += weights[j] * std::pow(w.tap[j] - w.x, p);
    return m;
}

/// Fractional offsets in [0, 1): the ends, the middle, and an irregular sweep.
std::vector<double> offsets(bool withZero) {
    std::vector<double> t;
    if (withZero) t.push_back(0.0);
    for (int i = 1; i < 40; ++i) t.push_back(i / 40.0 + 0.0031 * std::sin(3.0 * i));
    t.push_back(0.5);
    t.push_back(1e-9);
    t.push_back(1.0 - 1e-9);
    return t;
}

void checkMoments(const KernelSpec& k, double t) {
    SCOPED_TRACE(k.name() + " at t=" + std::to_string(t));
    const Weights w = weightsAt(k, t);
    const double tol = 1e-12;
    EXPECT_NEAR(moment(w, w.w0, 0), 1.0, tol);
    EXPECT_NEAR(moment(w, w.w1, 0), 0.0, tol);
    EXPECT_NEAR(moment(w, w.w1, 1), 1.0, tol);
    EXPECT_NEAR(moment(w, w.w2, 0), 0.0, tol);
    EXPECT_NEAR(moment(w, w.w2, 1), 0.0, tol);
    EXPECT_NEAR(0.5 * moment(w, w.w2, 2), 1.0, tol);
}

// Between voxels (t in (0,1)) every kernel's weights have the moments that make value,
// gradient and Hessian exact up to the order the kernel promises.
TEST(Kernel, MomentsBetweenVoxels) {
    for (const KernelSpec& k : allKernels()) {
        for (double t : offsets(false)) checkMoments(k, t);
    }
}

// Exactly at a voxel (t = 0) the kernels that are C2 (central's stencil, B-spline, Gaussian)
// have the same moments.
TEST(Kernel, MomentsAtVoxels) {
    for (const KernelSpec& k : allKernels()) {
        if (k.type != KernelType::CatmullRom) checkMoments(k, 0.0);
    }
}

// Catmull-Rom is only C1: its second derivative jumps at the knots. At t = 0 the code picks
// the outer-piece value on both sides of the centre tap (w2 = {2, -5, 2, 0}), so w2 sums to
// -1 and gives 2 f'' - f instead of f'': the Hessian of a constant field is not zero there.
// LIBRARY BUG (reported, not fixed here): see DerivativesBug.CatmullRomHessianAtVoxels.
TEST(Kernel, CatmullRomSecondDerivativeMomentsAtVoxels) {
    checkMoments(KernelSpec::parse("catmull-rom"), 0.0);
}

// The first-derivative and value weights of Catmull-Rom are continuous, so they are right
// at t = 0 even though w2 is not.
TEST(Kernel, CatmullRomValueAndSlopeAtVoxels) {
    const Weights w = weightsAt(KernelSpec::parse("catmull-rom"), 0.0);
    EXPECT_NEAR(moment(w, w.w0, 0), 1.0, 1e-15);
    EXPECT_NEAR(moment(w, w.w0, 1), 0.0, 1e-15);
    EXPECT_NEAR(moment(w, w.w0, 2), 0.0, 1e-15);
    EXPECT_NEAR(moment(w, w.w1, 0), 0.0, 1e-15);
    EXPECT_NEAR(moment(w, w.w1, 1), 1.0, 1e-15);
    EXPECT_NEAR(moment(w, w.w1, 2), 0.0, 1e-15);
}

// Orders of reproduction that distinguish the kernels.
TEST(Kernel, ValueMomentsByKernel) {
    for (double t : offsets(true)) {
        SCOPED_TRACE("t=" + std::to_string(t));
        // B-spline and Catmull-Rom reproduce ramps; Catmull-Rom also quadratics; the
        // B-spline's second moment is its variance, 1/3 voxel^2, at every offset.
        const Weights b = weightsAt(KernelSpec::parse("bspline"), t);
        EXPECT_NEAR(moment(b, b.w0, 1), 0.0, 1e-14);
        EXPECT_NEAR(moment(b, b.w0, 2), 1.0 / 3.0, 1e-14);
        const Weights c = weightsAt(KernelSpec::parse("catmull-rom"), t);
        EXPECT_NEAR(moment(c, c.w0, 1), 0.0, 1e-14);
        EXPECT_NEAR(moment(c, c.w0, 2), 0.0, 1e-14);
        EXPECT_NEAR(moment(c, c.w1, 2), 0.0, 1e-14);  // exact slope of a quadratic
        // Central: linear interpolation reproduces ramps; its slope is exact for quadratics.
        const Weights l = weightsAt(KernelSpec::parse("central"), t);
        EXPECT_NEAR(moment(l, l.w0, 1), 0.0, 1e-14);
        EXPECT_NEAR(moment(l, l.w1, 2), 0.0, 1e-14);
        // Gaussians: w2 is corrected for constants, ramps and quadratics, but w0 only for
        // constants and w1 for constants and ramps. The 2r taps of a point sample are one
        // short on one side, so w0 keeps a first moment (value of a ramp off by up to
        // 4 sigma exp(-8) / (sigma sqrt(2 pi)) = 5.4e-4 voxel) and w1 a second moment
        // (slope of a quadratic off by up to 8e-3 |f''| voxel, measured for sigma >= 1).
        for (const char* g : {"gauss:0.8", "gauss:1", "gauss:1.5"}) {
            const Weights w = weightsAt(KernelSpec::parse(g), t);
            EXPECT_NEAR(moment(w, w.w0, 1), 0.0, 1.5e-3) << g;
            EXPECT_NEAR(moment(w, w.w1, 2), 0.0, 2.5e-2) << g;
        }
    }
}

// Interpolating kernels: at a voxel the value weights are a unit impulse on that voxel.
TEST(Kernel, InterpolatingKernelsAreImpulsesAtVoxels) {
    for (const char* name : {"central", "catmull-rom"}) {
        const Weights w = weightsAt(KernelSpec::parse(name), 0.0);
        for (size_t j = 0; j < w.tap.size(); ++j) {
            EXPECT_NEAR(w.w0[j], w.tap[j] == w.x ? 1.0 : 0.0, 1e-15) << name << " tap " << j;
        }
    }
    // The B-spline is not interpolating: it has weights 1/6, 2/3, 1/6 at a voxel.
    const Weights b = weightsAt(KernelSpec::parse("bspline"), 0.0);
    EXPECT_NEAR(b.w0[1], 2.0 / 3.0, 1e-15);
    EXPECT_NEAR(b.w0[0], 1.0 / 6.0, 1e-15);
    EXPECT_NEAR(b.w0[2], 1.0 / 6.0, 1e-15);
}

// Across a cell boundary (x -> 8 from below, then x = 8 with the taps shifted by one) the
// weights of the shared taps match: the end taps enter and leave with zero weight (the
// Gaussian through its window).
TEST(Kernel, ValueWeightsContinuousAcrossCells) {
    for (const KernelSpec& k : allKernels()) {
        const Weights lo = weightsAt(k, 1.0 - 1e-10);  // x -> 8 from below
        const Weights hi = weightsAt(k, 1.0);          // x = 8: taps shifted by one
        const int n = k.taps();
        const double tol = 1e-8;
        // Tap j of hi is tap j+1 of lo; the first tap of lo and the last of hi carry ~0.
        for (int j = 0; j + 1 < n; ++j) {
            EXPECT_NEAR(lo.w0[j + 1], hi.w0[j], tol) << k.name() << " tap " << j;
            EXPECT_NEAR(lo.w1[j + 1], hi.w1[j], tol) << k.name() << " tap " << j;
            // Catmull-Rom is C1: its w2 jumps at the knots by design.
            if (k.type != KernelType::CatmullRom) {
                EXPECT_NEAR(lo.w2[j + 1], hi.w2[j], tol) << k.name() << " tap " << j;
            }
        }
        EXPECT_NEAR(lo.w0[0], 0.0, 1e-8) << k.name();
        EXPECT_NEAR(hi.w0[n - 1], 0.0, 1e-8) << k.name();
    }
}

TEST(Kernel, TapsAndRadius) {
    EXPECT_EQ(KernelSpec::parse("central").taps(), 4);
    EXPECT_EQ(KernelSpec::parse("bspline").taps(), 4);
    EXPECT_EQ(KernelSpec::parse("catmull-rom").taps(), 4);
    EXPECT_EQ(KernelSpec::parse("bspline").voxelRadius(), 1);
    EXPECT_EQ(KernelSpec::parse("gauss:1").taps(), 8);
    // The window is zero at the cut (4 voxels), so voxel samples use the 3 taps inside it.
    EXPECT_EQ(KernelSpec::parse("gauss:1").voxelRadius(), 3);
    // Catmull-Rom at voxels takes the right-hand limit of its second derivative: taps -2..2.
    EXPECT_EQ(KernelSpec::parse("catmull-rom").voxelRadius(), 2);
    EXPECT_EQ(KernelSpec::parse("gauss:0.8").taps(), 8);   // 2 * ceil(3.2)
    EXPECT_EQ(KernelSpec::parse("gauss:1.5").taps(), 12);  // 2 * ceil(6)
    EXPECT_EQ(KernelSpec::parse("gauss:4").taps(), 32);
    for (const KernelSpec& k : allKernels()) EXPECT_EQ(k.taps() % 2, 0) << k.name();
}

TEST(Kernel, NamesRoundTrip) {
    for (const char* name : {"central", "bspline", "catmull-rom", "gauss:0.8", "gauss:1.5",
                             "gauss:1", "gauss:4", "gauss:0.5", "gauss:2.25"}) {
        const KernelSpec k = KernelSpec::parse(name);
        EXPECT_EQ(k.name(), name);
        EXPECT_EQ(KernelSpec::parse(k.name()), k) << name;
    }
    EXPECT_EQ(KernelSpec::parse("central").type, KernelType::Central);
    EXPECT_EQ(KernelSpec::parse("bspline").type, KernelType::BSpline);
    EXPECT_EQ(KernelSpec::parse("catmull-rom").type, KernelType::CatmullRom);
    const KernelSpec g = KernelSpec::parse("gauss:1.5");
    EXPECT_EQ(g.type, KernelType::Gaussian);
    EXPECT_DOUBLE_EQ(g.sigma, 1.5);
    EXPECT_FALSE(KernelSpec::parse("gauss:1.5") == KernelSpec::parse("gauss:0.8"));
    EXPECT_FALSE(KernelSpec::parse("bspline") == KernelSpec::parse("catmull-rom"));
    // sigma only matters for Gaussians.
    KernelSpec a{KernelType::BSpline, 1.0}, b{KernelType::BSpline, 2.0};
    EXPECT_EQ(a, b);
}

TEST(Kernel, BadNamesAreUsageErrors) {
    for (const char* bad :
         {"gauss:", "gauss:0.1", "gauss:abc", "foo", "", "gauss:1.5x", "gauss:4.5", "gauss:-1",
          "gauss:nan", "gauss:inf", "Bspline", "bspline ", "gauss"}) {
        try {
            KernelSpec::parse(bad);
            ADD_FAILURE() << "'" << bad << "' was accepted";
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), ErrorKind::Usage) << bad;
            EXPECT_EQ(e.exitCode(), 2) << bad;
            EXPECT_FALSE(std::string(e.what()).empty()) << bad;
        } catch (...) {
            ADD_FAILURE() << "'" << bad << "' threw something other than vdbhatch::Error";
        }
    }
}

}  // namespace
}  // namespace vdbhatch

namespace vdbhatch {
namespace {

// Third-derivative weights (ridges and valleys) see no constant, ramp or quadratic, and every
// kernel but Catmull-Rom gives a cubic u^3/6 a third derivative of 1 between voxels and at
// them (Catmull-Rom reproduces only quadratics: its third derivative of a cubic is exact on
// average, not pointwise). The probe path's closed-form B-spline weights equal the general ones.
TEST(Kernel, ThirdDerivativeWeightsHaveTheirMoments) {
    for (const KernelSpec& k : test::allKernels()) {
        const int n = k.taps();
        for (double t : offsets(true)) {
            SCOPED_TRACE(k.name() + " at t=" + std::to_string(t));
            std::vector<double> u(n), w0(n), w1(n), w2(n), w3(n), b0(n), b1(n), b2(n), b3(n);
            for (int j = 0; j < n; ++j) u[j] = t + (n / 2 - 1 - j);
            kernelWeights(k, u.data(), n, w0.data(), w1.data(), w2.data(), w3.data());
            kernelWeightsAt(k, t, b0.data(), b1.data(), b2.data(), b3.data());
            // Asking for w3 changes nothing else.
            std::vector<double> c0(n), c1(n), c2(n);
            kernelWeights(k, u.data(), n, c0.data(), c1.data(), c2.data());
            EXPECT_EQ(c0, w0);
            EXPECT_EQ(c1, w1);
            EXPECT_EQ(c2, w2);
            double m[4] = {0, 0, 0, 0};
            for (int j = 0; j < n; ++j) {
                for (int p = 0; p < 4; ++p) m[p] += w3[j] * std::pow(-u[j], p);
                EXPECT_NEAR(w3[j], b3[j], 1e-12) << "tap " << j;
                EXPECT_NEAR(w2[j], b2[j], 1e-13) << "tap " << j;
            }
            EXPECT_NEAR(m[0], 0.0, 1e-11);
            EXPECT_NEAR(m[1], 0.0, 1e-11);
            EXPECT_NEAR(m[2], 0.0, 1e-11);
            if (k.type != KernelType::CatmullRom) {
                EXPECT_NEAR(m[3] / 6.0, 1.0, 1e-11);
            }
        }
    }
}

// The probe path's per-fraction weights equal the general ones at the same taps, for every
// kernel (the B-spline's closed form included).
TEST(Kernel, WeightsAtAFractionMatchTheGeneralForm) {
    for (const KernelSpec& k : test::allKernels()) {
        const int n = k.taps();
        for (double t : {0.0, 1e-9, 0.25, 0.5, 0.731, 1.0 - 1e-9}) {
            std::vector<double> u(n), a0(n), a1(n), a2(n), b0(n), b1(n), b2(n);
            for (int j = 0; j < n; ++j) u[j] = t + (n / 2 - 1 - j);
            kernelWeights(k, u.data(), n, a0.data(), a1.data(), a2.data());
            kernelWeightsAt(k, t, b0.data(), b1.data(), b2.data());
            for (int j = 0; j < n; ++j) {
                EXPECT_NEAR(a0[j], b0[j], 1e-14) << k.name() << " t " << t << " tap " << j;
                EXPECT_NEAR(a1[j], b1[j], 1e-14) << k.name() << " t " << t << " tap " << j;
                EXPECT_NEAR(a2[j], b2[j], 1e-13) << k.name() << " t " << t << " tap " << j;
            }
        }
    }
}

}  // namespace
}  // namespace vdbhatch
