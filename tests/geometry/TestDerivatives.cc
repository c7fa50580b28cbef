// Derivative reconstruction: quadratic polynomials sampled on grids with various transforms
// must come back (gradient, Hessian, and value where the kernel interpolates) at arbitrary
// points, in world units; the bulk per-leaf path must agree with point sampling.
#include <gtest/gtest.h>
#include <openvdb/openvdb.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/Volume.h>
#include <vdbhatch/geometry/Derivatives.h>
#include <vdbhatch/geometry/Kernel.h>
#include <vdbhatch/io/VolumeFile.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <mutex>
#include <random>
#include <string>
#include <vector>

#include "TestUtil.h"

namespace vdbhatch {
namespace {

using test::allKernels;

using openvdb::Coord;
using openvdb::Vec3d;
using openvdb::math::Mat3d;

/// Prints measured errors when VDBHATCH_TEST_VERBOSE is set (how the tolerances were chosen).
void report(const std::string& what, double value) {
    if (std::getenv("VDBHATCH_TEST_VERBOSE"))
        std::printf("  [measured] %s: %.3g\n", what.c_str(), value);
}

double frob(const Mat3d& m) {
    double s = 0.0;
    for (int i = 0; i < 9; ++i) s += m.asPointer()[i] * m.asPointer()[i];
    return std::sqrt(s);
}

/// f(w) = c + g.(w - o) + (w - o)^T A (w - o) / 2 in world coordinates, with mixed terms.
struct Quadratic {
    Vec3d origin{0.0};
    double c = 0.7;
    Vec3d g{0.9, -0.6, 0.35};
    Mat3d A{0.30,  0.12,  -0.07,  //
            0.12,  -0.22, 0.09,   //
            -0.07, 0.09,  0.17};

    double value(const Vec3d& w) const {
        const Vec3d p = w - origin;
        return c + g.dot(p) + 0.5 * p.dot(A * p);
    }
    Vec3d gradient(const Vec3d& w) const { return g + A * (w - origin); }
};

/// A grid with every voxel of the index box @a box active and set to @a f at its centre.
openvdb::FloatGrid::Ptr sampleQuadratic(const Quadratic& f, openvdb::math::Transform::Ptr xform,
                                        const openvdb::CoordBBox& box) {
    initialize();
    auto grid = openvdb::FloatGrid::create(0.0f);
    grid->setTransform(xform);
    auto acc = grid->getAccessor();
    for (auto it = box.begin(); it; ++it) {
        acc.setValue(*it, static_cast<float>(f.value(xform->indexToWorld(*it))));
    }
    return grid;
}

/// The Jacobian of index -> world (columns are the images of the index axes).
Mat3d jacobian(const openvdb::math::Transform& xform) {
    const Vec3d o = xform.indexToWorld(Vec3d(0.0));
    Mat3d J;
    for (int c = 0; c < 3; ++c) {
        Vec3d e(0.0);
        e[c] = 1.0;
        const Vec3d col = xform.indexToWorld(e) - o;
        for (int r = 0; r < 3; ++r) J(r, c) = col[r];
    }
    return J;
}

double trace(const Mat3d& m) { return m(0, 0) + m(1, 1) + m(2, 2); }

/// One configuration of the quadratic test: a transform and an index box.
struct GridSetup {
    std::string name;
    openvdb::math::Transform::Ptr xform;
    Coord lo;
    int size = 24;
};

std::vector<GridSetup> setups() {
    std::vector<GridSetup> s;
    s.push_back({"unit", openvdb::math::Transform::createLinearTransform(1.0), Coord(0), 24});
    {
        auto x = openvdb::math::Transform::createLinearTransform(1.0);
        x->preScale(Vec3d(1.0, 1.0, 2.0));
        s.push_back({"aniso(1,1,2)", x, Coord(-7, 3, -12), 24});
    }
    {
        auto x = openvdb::math::Transform::createLinearTransform(1.0);
        x->postScale(Vec3d(0.5, 0.8, 1.3));
        x->postRotate(0.7, openvdb::math::X_AXIS);
        x->postRotate(-0.4, openvdb::math::Y_AXIS);
        x->postRotate(1.1, openvdb::math::Z_AXIS);
        x->postTranslate(Vec3d(10.0, -20.0, 5.0));
        s.push_back({"rotated", x, Coord(-3, -11, 4), 24});
    }
    {
        auto x = openvdb::math::Transform::createLinearTransform(1.0);
        x->postScale(Vec3d(0.7, 0.7, 1.1));
        x->postShear(0.3, openvdb::math::X_AXIS, openvdb::math::Y_AXIS);
        x->postRotate(0.5, openvdb::math::Z_AXIS);
        x->postTranslate(Vec3d(-3.0, 4.0, 1.5));
        s.push_back({"sheared", x, Coord(0), 24});
    }
    {
        auto x = openvdb::math::Transform::createLinearTransform(1.0);
        x->preScale(Vec3d(1.0, 1.0, 2.0));
        s.push_back({"far(1e5)", x, Coord(100000, -100003, 99998), 24});
    }
    return s;
}

struct Errors {
    double value = 0, gradient = 0, hessian = 0;
};

/// Samples @a n random points whose kernel footprint lies inside the box and returns the
/// largest errors, relative to the largest |f| and |gradient| over the box and to |A|.
/// The second moment sum_j w0_j (tap_j - x)^2 of a kernel's value weights at index x along one
/// axis: how far a smoothing kernel blurs a quadratic there.
double valueSecondMoment(const KernelSpec& k, double x, int taps, int first) {
    std::vector<double> u(taps), w0(taps), w1(taps), w2(taps);
    for (int j = 0; j < taps; ++j) u[j] = x - (first + j);
    kernelWeights(k, u.data(), taps, w0.data(), w1.data(), w2.data());
    double m = 0.0;
    for (int j = 0; j < taps; ++j) m += w0[j] * u[j] * u[j];
    return m;
}

Errors quadraticErrors(const GridSetup& s, const KernelSpec& k, int n, unsigned seed) {
    Quadratic f;
    const Vec3d mid = Vec3d(s.lo.asVec3d()) + Vec3d(0.5 * (s.size - 1));
    f.origin = s.xform->indexToWorld(mid);
    const openvdb::CoordBBox box(s.lo, s.lo + Coord(s.size - 1));
    auto grid = sampleQuadratic(f, s.xform, box);
    DerivativeSampler sampler(*grid, k);
    const Mat3d J = jacobian(*s.xform);
    const Mat3d Aindex = J.transpose() * f.A * J;
    // Interior: floor(x) - taps/2 + 1 >= lo and floor(x) + taps/2 <= lo + size - 1.
    const int half = k.taps() / 2;
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> uni(half - 1.0 + 1e-3, s.size - 1 - half + 1.0 - 1e-3);
    double gradScale = 0.0, valueScale = 0.0;
    for (auto it = box.begin(); it; ++it) {
        const Vec3d w = s.xform->indexToWorld(*it);
        gradScale = std::max(gradScale, f.gradient(w).length());
        valueScale = std::max(valueScale, std::abs(f.value(w)));
    }
    Errors e;
    for (int i = 0; i < n; ++i) {
        const Vec3d ijk = s.lo.asVec3d() + Vec3d(uni(rng), uni(rng), uni(rng));
        const Vec3d w = s.xform->indexToWorld(ijk);
        const Derivatives d = sampler.atWorld(w);
        double expected = f.value(w);
        // Smoothing kernels shift the value of a quadratic by its (index-space) curvature.
        if (k.type == KernelType::BSpline) expected += trace(Aindex) / 6.0;
        // The windowed Gaussian: by its actual second moment per axis (w0 has no first moment).
        if (k.type == KernelType::Gaussian) {
            for (int a = 0; a < 3; ++a) {
                const int first = static_cast<int>(std::floor(ijk[a])) - k.taps() / 2 + 1;
                expected += 0.5 * valueSecondMoment(k, ijk[a], k.taps(), first) * Aindex(a, a);
            }
        }
        e.value = std::max(e.value, std::abs(d.value - expected) / valueScale);
        e.gradient = std::max(e.gradient, (d.gradient - f.gradient(w)).length() / gradScale);
        e.hessian = std::max(e.hessian, frob(d.hessian - f.A) / frob(f.A));
    }
    return e;
}

TEST(Derivatives, LinearMapRoundTrip) {
    for (const GridSetup& s : setups()) {
        const LinearMap map(*s.xform);
        for (const Vec3d& x : {Vec3d(0.0), Vec3d(1.25, -3.5, 7.75), Vec3d(1e5, -1e5, 3e4)}) {
            const Vec3d w = map.indexToWorld(x);
            EXPECT_LT((w - s.xform->indexToWorld(x)).length(), 1e-9 * (1.0 + w.length())) << s.name;
            EXPECT_LT((map.worldToIndex(w) - x).length(), 1e-9 * (1.0 + x.length())) << s.name;
        }
    }
    auto aniso = openvdb::math::Transform::createLinearTransform(1.0);
    aniso->preScale(Vec3d(0.5, 1.0, 2.0));
    EXPECT_NEAR(LinearMap(*aniso).minVoxelSize(), 0.5, 1e-12);
    EXPECT_NEAR(LinearMap(*setups()[2].xform).minVoxelSize(), 0.5, 1e-12);  // rotation kept
}

// Gradient and Hessian of a quadratic, in world units, for every kernel and every transform.
TEST(Derivatives, QuadraticGradientAndHessianAllKernels) {
    for (const GridSetup& s : setups()) {
        for (const KernelSpec& k : allKernels()) {
            SCOPED_TRACE(s.name + " / " + k.name());
            const Errors e = quadraticErrors(s, k, 150, 17u);
            report(s.name + " " + k.name() + " gradient", e.gradient);
            report(s.name + " " + k.name() + " hessian", e.hessian);
            // Float storage of the samples limits these: measured gradient <= 5e-7 and Hessian
            // <= 5e-5 (Catmull-Rom, whose w2 is largest). Gaussian weights are corrected to
            // reproduce quadratics too (measured gradient <= 2e-8, Hessian <= 4e-7).
            EXPECT_LT(e.gradient, 1e-5);
            EXPECT_LT(e.hessian, 2e-4);
        }
    }
}

// Values: Catmull-Rom (and bspline-qi) reproduce quadratics; the B-spline offsets them by
// trace(H_index)/6 and the Gaussian by sigma^2 trace(H_index)/2, which tests both against the same
// truth.
TEST(Derivatives, QuadraticValues) {
    for (const GridSetup& s : setups()) {
        for (const KernelSpec& k : allKernels()) {
            if (k.type == KernelType::Central) continue;  // trilinear: see CentralValueIsTrilinear
            SCOPED_TRACE(s.name + " / " + k.name());
            const Errors e = quadraticErrors(s, k, 150, 23u);
            report(s.name + " " + k.name() + " value", e.value);
            EXPECT_LT(e.value, k.type == KernelType::Gaussian ? 1e-3 : 1e-5);
        }
    }
}

// Central differences interpolate linearly between voxels: exact at voxels, and between them
// off by at most (1/8) sum_i |H_ii| (index units) for a quadratic.
TEST(Derivatives, CentralValueIsTrilinear) {
    const GridSetup s = setups()[1];
    Quadratic f;
    const Vec3d mid = s.lo.asVec3d() + Vec3d(11.5);
    f.origin = s.xform->indexToWorld(mid);
    auto grid = sampleQuadratic(f, s.xform, openvdb::CoordBBox(s.lo, s.lo + Coord(23)));
    DerivativeSampler sampler(*grid, KernelSpec::parse("central"));
    const Mat3d J = jacobian(*s.xform);
    const Mat3d Ai = J.transpose() * f.A * J;
    const double bound = (std::abs(Ai(0, 0)) + std::abs(Ai(1, 1)) + std::abs(Ai(2, 2))) / 8.0;
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> uni(3.0, 19.0);
    for (int i = 0; i < 100; ++i) {
        const Vec3d ijk = s.lo.asVec3d() + Vec3d(uni(rng), uni(rng), uni(rng));
        const Derivatives d = sampler.atIndex(ijk);
        EXPECT_LE(std::abs(d.value - f.value(s.xform->indexToWorld(ijk))), bound + 1e-4);
        const Vec3d v(std::round(ijk[0]), std::round(ijk[1]), std::round(ijk[2]));
        EXPECT_NEAR(sampler.atIndex(v).value, f.value(s.xform->indexToWorld(v)), 1e-4);
    }
}

// Far from the origin the same local field gives the same answers as near it.
TEST(Derivatives, FarFromOriginMatchesNear) {
    const std::vector<GridSetup> all = setups();
    const GridSetup& nearS = all[1];  // aniso (1,1,2)
    const GridSetup& farS = all[4];   // aniso (1,1,2), index offset ~1e5
    for (const KernelSpec& k : allKernels()) {
        Quadratic fn, ff;
        fn.origin = nearS.xform->indexToWorld(nearS.lo.asVec3d() + Vec3d(11.5));
        ff.origin = farS.xform->indexToWorld(farS.lo.asVec3d() + Vec3d(11.5));
        auto gn =
            sampleQuadratic(fn, nearS.xform, openvdb::CoordBBox(nearS.lo, nearS.lo + Coord(23)));
        auto gf = sampleQuadratic(ff, farS.xform, openvdb::CoordBBox(farS.lo, farS.lo + Coord(23)));
        DerivativeSampler sn(*gn, k), sf(*gf, k);
        std::mt19937 rng(9);
        const int half = k.taps() / 2;
        std::uniform_real_distribution<double> uni(half, 23.0 - half);
        double worst = 0.0;
        for (int i = 0; i < 50; ++i) {
            const Vec3d rel(uni(rng), uni(rng), uni(rng));
            const Derivatives a = sn.atWorld(nearS.xform->indexToWorld(nearS.lo.asVec3d() + rel));
            const Derivatives b = sf.atWorld(farS.xform->indexToWorld(farS.lo.asVec3d() + rel));
            worst = std::max({worst, std::abs(a.value - b.value),
                              (a.gradient - b.gradient).length(), frob(a.hessian - b.hessian)});
        }
        report("far vs near " + k.name(), worst);
        // Fractional positions lose ~1e-11 voxel at 1e5; nothing else may differ.
        EXPECT_LT(worst, 1e-7) << k.name();
    }
}

/// A smooth non-polynomial field on a box that straddles leaf boundaries, plus background
/// (inactive) voxels around it, so bulk and point sampling see edges too.
openvdb::FloatGrid::Ptr smoothField(openvdb::math::Transform::Ptr xform) {
    initialize();
    auto grid = openvdb::FloatGrid::create(-1.5f);
    grid->setTransform(xform);
    auto acc = grid->getAccessor();
    const openvdb::CoordBBox box(Coord(-5, -3, 2), Coord(13, 12, 19));
    for (auto it = box.begin(); it; ++it) {
        const Vec3d p = (*it).asVec3d();
        const double v = 3.0 * std::sin(0.31 * p[0] + 0.17 * p[1]) * std::cos(0.23 * p[2]) +
                         0.02 * p[0] * p[2] - 0.01 * p[1] * p[1];
        acc.setValue(*it, static_cast<float>(v));
    }
    return grid;
}

using LeafResults = std::map<Coord, std::vector<Derivatives>>;

LeafResults bulk(const openvdb::FloatGrid& grid, const KernelSpec& k, bool threaded) {
    LeafResults out;
    std::mutex m;
    forEachLeafDerivatives(
        grid, k,
        [&](const FloatLeaf& leaf, const Derivatives* d) {
            std::vector<Derivatives> v(d, d + FloatLeaf::SIZE);
            std::lock_guard<std::mutex> lock(m);
            EXPECT_TRUE(out.emplace(leaf.origin(), std::move(v)).second) << "leaf visited twice";
        },
        threaded);
    return out;
}

double difference(const Derivatives& a, const Derivatives& b) {
    return std::max({std::abs(a.value - b.value), (a.gradient - b.gradient).length(),
                     frob(a.hessian - b.hessian)});
}

// The reconstructed grid (value passes alone) holds the full bulk pass's values at every
// voxel of every leaf, and keeps the grid's topology.
TEST(Derivatives, ReconstructedGridHoldsTheKernelsValues) {
    auto grid = smoothField(setups()[2].xform);
    for (const KernelSpec& k : allKernels()) {
        SCOPED_TRACE(k.name());
        const openvdb::FloatGrid::Ptr rec = reconstructedGrid(*grid, k);
        EXPECT_EQ(rec->tree().leafCount(), grid->tree().leafCount());
        EXPECT_EQ(rec->activeVoxelCount(), grid->activeVoxelCount());
        double worst = 0.0, scale = 0.0;
        forEachLeafDerivatives(
            *grid, k,
            [&](const FloatLeaf& leaf, const Derivatives* d) {
                const FloatLeaf* r = rec->tree().probeConstLeaf(leaf.origin());
                ASSERT_NE(r, nullptr);
                for (openvdb::Index i = 0; i < FloatLeaf::SIZE; ++i) {
                    worst = std::max(worst, std::abs(double(r->getValue(i)) - d[i].value));
                    scale = std::max(scale, std::abs(d[i].value));
                }
            },
            false);
        EXPECT_LE(worst, 1e-6 * scale);
    }
}

/// A sphere's distance in voxels from (24, 20, 16) with noise of +-@a noise, over a box of
/// 80 x 64 x 56 voxels (7 x 8 x 7 leaves and parts), background 30: many leaves far from the
/// surface at 10, some near it, and noise that can reach it from a leaf away.
openvdb::FloatGrid::Ptr noisySphere(float noise) {
    initialize();
    auto grid = openvdb::FloatGrid::create(30.0f);
    auto acc = grid->getAccessor();
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(-noise, noise);
    const openvdb::CoordBBox box(Coord(-20, -12, -20), Coord(59, 51, 35));
    for (auto it = box.begin(); it; ++it) {
        const Vec3d p = (*it).asVec3d() - Vec3d(24, 20, 16);
        acc.setValue(*it, static_cast<float>(p.length()) + u(rng));
    }
    return grid;
}

/// Zero over the same box, with 60 voxels of 30 at random: where the surface lies depends on
/// samples up to the kernel's reach and a voxel more from a leaf, and (with iso below zero)
/// on bspline-qi's negative weights, which ring below zero around a spike.
openvdb::FloatGrid::Ptr spikes() {
    initialize();
    auto grid = openvdb::FloatGrid::create(0.0f);
    auto acc = grid->getAccessor();
    const openvdb::CoordBBox box(Coord(-20, -12, -20), Coord(59, 51, 35));
    for (auto it = box.begin(); it; ++it) acc.setValue(*it, 0.0f);
    std::mt19937 rng(11);
    for (int n = 0; n < 60; ++n) {
        const Coord c(std::uniform_int_distribution<int>(-20, 59)(rng),
                      std::uniform_int_distribution<int>(-12, 51)(rng),
                      std::uniform_int_distribution<int>(-20, 35)(rng));
        acc.setValue(c, 30.0f);
    }
    return grid;
}

// The band reconstruction (surfaceBand, reconstructedSurface) keeps, bit for bit, the full
// reconstruction's values in every leaf it keeps; a leaf it leaves out becomes a tile on the
// side of the iso-value where the full reconstruction lies in that leaf and a voxel around it,
// strictly: no cell that meets the surface loses a corner. Every kernel, negative weights and
// a reach past the next leaf (gauss:3) included; around a sphere the band leaves most leaves
// out.
TEST(Derivatives, TheSurfaceBandKeepsEveryLeafTheSurfaceCanReach) {
    std::vector<KernelSpec> kernels = allKernels();
    kernels.push_back(KernelSpec::parse("gauss:3"));
    struct Scene {
        openvdb::FloatGrid::Ptr grid;
        std::vector<double> isos;
        bool sparse;  ///< the surface is far from most leaves
    };
    const Scene scenes[] = {{noisySphere(0.0f), {10.0, 3.5}, true},
                            {noisySphere(1.5f), {10.0}, true},
                            {spikes(), {0.5, -0.3, 1e-4}, false}};
    for (const Scene& scene : scenes) {
        const openvdb::FloatGrid::Ptr& grid = scene.grid;
        for (const KernelSpec& k : kernels) {
            for (const double iso : scene.isos) {
                SCOPED_TRACE(k.name() + " iso " + std::to_string(iso));
                const openvdb::FloatGrid::Ptr full = reconstructedGrid(*grid, k);
                const SurfaceBand band = surfaceBand(*grid, k, iso);
                const openvdb::FloatGrid::Ptr surface = reconstructedSurface(*grid, k, band);
                ASSERT_EQ(band.tiles.size(), grid->tree().leafCount());
                EXPECT_EQ(surface->tree().leafCount(), band.kept);
                if (scene.sparse) {
                    EXPECT_LT(band.kept, band.tiles.size() / 2);
                }
                auto fullAcc = full->getConstAccessor();
                auto surfaceAcc = surface->getConstAccessor();
                std::size_t i = 0;
                for (auto leaf = grid->tree().cbeginLeaf(); leaf; ++leaf, ++i) {
                    const Coord o = leaf->origin();
                    if (std::isnan(band.tiles[i])) {
                        const FloatLeaf* kept = surfaceAcc.probeConstLeaf(o);
                        const FloatLeaf* want = fullAcc.probeConstLeaf(o);
                        ASSERT_NE(kept, nullptr) << o;
                        ASSERT_TRUE(std::equal(kept->buffer().data(),
                                               kept->buffer().data() + FloatLeaf::SIZE,
                                               want->buffer().data()))
                            << o;
                        continue;
                    }
                    ASSERT_EQ(surfaceAcc.probeConstLeaf(o), nullptr) << o;
                    const float tile = band.tiles[i];
                    ASSERT_EQ(surfaceAcc.getValue(o), tile) << o;
                    const bool above = tile > iso;
                    const openvdb::CoordBBox around(o.offsetBy(-1), o.offsetBy(FloatLeaf::DIM));
                    for (auto v = around.begin(); v; ++v) {
                        const float r = fullAcc.getValue(*v);
                        ASSERT_TRUE(above ? r > iso : r < iso) << o << " at " << *v << ": " << r;
                    }
                }
            }
        }
    }
}

// The band from leaves' whole ranges (leafRangeBand) keeps every leaf surfaceBand keeps, and
// gives every other a tile on the side surfaceBand's lies, at most as far from the iso-value;
// on a noisy sphere in a dense box of noise it keeps fewer than all. Every kernel, gauss:3 (a
// reach past the next leaf) included, and a grid whose leaves are too sparse in their box.
TEST(Derivatives, TheBandFromLeafRangesHoldsTheSurfacesBand) {
    std::vector<KernelSpec> kernels = allKernels();
    kernels.push_back(KernelSpec::parse("gauss:3"));
    const openvdb::FloatGrid::Ptr dense = test::noisyBallScan(96, Vec3d(48.0));
    const struct {
        openvdb::FloatGrid::Ptr grid;
        double iso;
    } scenes[] = {{dense, 60.0}, {noisySphere(0.0f), 10.0}, {spikes(), 0.5}};
    for (const auto& scene : scenes) {
        for (const KernelSpec& k : kernels) {
            SCOPED_TRACE(k.name() + " iso " + std::to_string(scene.iso));
            const SurfaceBand exact = surfaceBand(*scene.grid, k, scene.iso);
            const SurfaceBand loose = leafRangeBand(*scene.grid, k, scene.iso);
            ASSERT_EQ(loose.tiles.size(), exact.tiles.size());
            EXPECT_GE(loose.kept, exact.kept);
            for (std::size_t i = 0; i < exact.tiles.size(); ++i) {
                const float e = exact.tiles[i], l = loose.tiles[i];
                if (std::isnan(e)) {
                    ASSERT_TRUE(std::isnan(l)) << i;
                } else if (!std::isnan(l)) {
                    ASSERT_EQ(l > scene.iso, e > scene.iso) << i;
                    ASSERT_LE(std::abs(l - scene.iso), std::abs(e - scene.iso)) << i;
                }
            }
            if (scene.grid == dense) {
                EXPECT_LT(loose.kept, loose.tiles.size() / 2);
            }
        }
    }
}

// A grid trimmed to the band's reach (trimToSurfaceReach) gives the surface of the whole grid,
// node for node, and every derivative within a voxel of a leaf the band keeps, third ones
// included, bit for bit; around a sphere it lets go of leaves. Every kernel, gauss:3 (a reach
// past the next leaf) included.
TEST(Derivatives, TrimmingToTheSurfacesReachChangesNothingOnTheSurface) {
    std::vector<KernelSpec> kernels = allKernels();
    kernels.push_back(KernelSpec::parse("gauss:3"));
    struct Scene {
        openvdb::FloatGrid::Ptr grid;
        double iso;
        bool sparse;
    };
    const Scene scenes[] = {
        {noisySphere(0.0f), 10.0, true}, {noisySphere(1.5f), 3.5, true}, {spikes(), 0.5, false}};
    std::mt19937 rng(3);
    for (const Scene& scene : scenes) {
        for (const KernelSpec& k : kernels) {
            SCOPED_TRACE(k.name() + " iso " + std::to_string(scene.iso));
            const openvdb::FloatGrid& grid = *scene.grid;
            const SurfaceBand band = surfaceBand(grid, k, scene.iso);
            const openvdb::FloatGrid::Ptr whole = reconstructedSurface(grid, k, band);
            const openvdb::FloatGrid::Ptr trimmed = grid.deepCopy();
            const SurfaceBand left = trimToSurfaceReach(*trimmed, k, band);
            EXPECT_EQ(left.tiles.size() + left.trimmed.size(), band.tiles.size());
            EXPECT_EQ(left.kept, band.kept);
            EXPECT_EQ(trimmed->tree().leafCount(), left.tiles.size());
            if (scene.sparse) {
                EXPECT_GT(left.trimmed.size(), band.tiles.size() / 16);
            }
            EXPECT_EQ(volumeFingerprint(*reconstructedSurface(*trimmed, k, left)),
                      volumeFingerprint(*whole));
            if (!left.trimmed.empty()) {  // the whole grid's band is another grid's
                EXPECT_THROW(reconstructedSurface(*trimmed, k, band), Error);
            }
            DerivativeSampler before(grid, k), after(*trimmed, k);
            std::uniform_real_distribution<double> u(-1.0, FloatLeaf::DIM);
            for (auto leaf = whole->tree().cbeginLeaf(); leaf; ++leaf) {
                for (int n = 0; n < 8; ++n) {
                    const Vec3d p = leaf->origin().asVec3d() + Vec3d(u(rng), u(rng), u(rng));
                    const Derivatives3 a = before.thirdAtWorld(grid.indexToWorld(p));
                    const Derivatives3 b = after.thirdAtWorld(grid.indexToWorld(p));
                    ASSERT_EQ(a.value, b.value) << p;
                    ASSERT_EQ(a.gradient, b.gradient) << p;
                    ASSERT_EQ(a.hessian, b.hessian) << p;
                    ASSERT_TRUE(
                        std::equal(&a.third[0][0][0], &a.third[0][0][0] + 27, &b.third[0][0][0]))
                        << p;
                    const Derivatives c = before.atIndex(p), d = after.atIndex(p);
                    ASSERT_EQ(c.value, d.value) << p;
                    ASSERT_EQ(c.gradient, d.gradient) << p;
                    ASSERT_EQ(c.hessian, d.hessian) << p;
                }
            }
        }
    }
}

// Bulk derivatives at the voxels of every leaf equal point sampling at those integer
// positions (converted to world), threaded or not; threading does not change one bit.
TEST(Derivatives, BulkEqualsPointSampling) {
    auto grid = smoothField(setups()[2].xform);
    const openvdb::Index64 leafCount = grid->tree().leafCount();
    ASSERT_GT(leafCount, 8u);
    const openvdb::CoordBBox box = grid->evalActiveVoxelBoundingBox();
    for (const KernelSpec& k : allKernels()) {
        SCOPED_TRACE(k.name());
        const LeafResults threaded = bulk(*grid, k, true);
        const LeafResults serial = bulk(*grid, k, false);
        ASSERT_EQ(threaded.size(), leafCount);
        ASSERT_EQ(serial.size(), leafCount);
        DerivativeSampler sampler(*grid, k);
        const int r = k.voxelRadius();
        const openvdb::CoordBBox inner(box.min() + Coord(r), box.max() - Coord(r));
        double worst = 0.0, worstInner = 0.0;
        for (const auto& [origin, values] : serial) {
            const auto& other = threaded.at(origin);
            for (openvdb::Index i = 0; i < FloatLeaf::SIZE; ++i) {
                // Bitwise equal between threaded and serial runs.
                ASSERT_EQ(values[i].value, other[i].value);
                for (int c = 0; c < 3; ++c) ASSERT_EQ(values[i].gradient[c], other[i].gradient[c]);
                for (int c = 0; c < 9; ++c) {
                    ASSERT_EQ(values[i].hessian.asPointer()[c], other[i].hessian.asPointer()[c]);
                }
                const Coord ijk = origin + FloatLeaf::offsetToLocalCoord(i);
                Derivatives p = sampler.atIndex(ijk.asVec3d());
                sampler.map().toWorld(p);
                const double e =
                    difference(values[i], p) / (1.0 + std::abs(p.value) + p.gradient.length());
                worst = std::max(worst, e);
                if (inner.isInside(ijk)) worstInner = std::max(worstInner, e);
            }
        }
        report("bulk vs atIndex " + k.name() + " (all voxels)", worst);
        report("bulk vs atIndex " + k.name() + " (inner voxels)", worstInner);
        // Every kernel reads the same nonzero taps at a voxel in both paths (the extra
        // between-voxel tap, and the Gaussian's taps at its window's edge, weigh zero).
        EXPECT_LT(worst, 1e-9);
    }
}

// The bulk path reproduces quadratics exactly at interior voxels, for the kernels whose
// voxel stencils are right (central, B-spline, Gaussian).
TEST(Derivatives, BulkReproducesQuadratics) {
    const GridSetup s = setups()[2];
    Quadratic f;
    const Vec3d mid = s.lo.asVec3d() + Vec3d(11.5);
    f.origin = s.xform->indexToWorld(mid);
    auto grid = sampleQuadratic(f, s.xform, openvdb::CoordBBox(s.lo, s.lo + Coord(23)));
    const Mat3d J = jacobian(*s.xform);
    const double offsetB = trace(J.transpose() * f.A * J) / 6.0;
    double gradScale = 0.0;
    for (int i = 0; i < 8; ++i) {
        const Vec3d corner = s.lo.asVec3d() + Vec3d(i & 1 ? 23 : 0, i & 2 ? 23 : 0, i & 4 ? 23 : 0);
        gradScale = std::max(gradScale, f.gradient(s.xform->indexToWorld(corner)).length());
    }
    for (const char* name : {"central", "bspline", "gauss:0.8", "gauss:1.5"}) {
        const KernelSpec k = KernelSpec::parse(name);
        const int r = k.voxelRadius();
        const openvdb::CoordBBox inner(s.lo + Coord(r), s.lo + Coord(23 - r));
        double ev = 0, eg = 0, eh = 0;
        std::size_t seen = 0;
        forEachLeafDerivatives(
            *grid, k,
            [&](const FloatLeaf& leaf, const Derivatives* d) {
                for (openvdb::Index i = 0; i < FloatLeaf::SIZE; ++i) {
                    const Coord ijk = leaf.offsetToGlobalCoord(i);
                    if (!inner.isInside(ijk)) continue;
                    const Vec3d w = s.xform->indexToWorld(ijk);
                    double expected = f.value(w);
                    if (k.type == KernelType::BSpline) expected += offsetB;
                    if (k.type == KernelType::Gaussian) {
                        expected += 0.5 * valueSecondMoment(k, 0.0, 2 * r + 1, -r) *
                                    trace(J.transpose() * f.A * J);
                    }
                    ev = std::max(ev, std::abs(d[i].value - expected));
                    eg = std::max(eg, (d[i].gradient - f.gradient(w)).length() / gradScale);
                    eh = std::max(eh, frob(d[i].hessian - f.A) / frob(f.A));
                    ++seen;
                }
            },
            false);
        EXPECT_EQ(seen, static_cast<std::size_t>(inner.volume())) << name;
        report(std::string("bulk quadratic value ") + name, ev);
        report(std::string("bulk quadratic gradient ") + name, eg);
        report(std::string("bulk quadratic hessian ") + name, eh);
        // Voxel stencils are symmetric, so even the Gaussian's moments vanish here; what is
        // left is float storage of the samples (measured: value <= 2e-5 absolute, gradient
        // <= 2e-7 and Hessian <= 5e-5 relative).
        EXPECT_LT(ev, 1e-4) << name;
        EXPECT_LT(eg, 1e-5) << name;
        EXPECT_LT(eh, 2e-4) << name;
    }
}

// Catmull-Rom's second derivative jumps at voxels; samples there take the limit from the
// right (as points between voxels do), so the Hessian of a quadratic is exact at voxels too,
// in point samples and in the bulk pass (regression: w2 = {2, -5, 2} once summed to -1).
TEST(Derivatives, CatmullRomHessianAtVoxels) {
    const GridSetup s = setups()[0];
    Quadratic f;
    f.origin = Vec3d(11.5);
    auto grid = sampleQuadratic(f, s.xform, openvdb::CoordBBox(Coord(0), Coord(23)));
    const KernelSpec k = KernelSpec::parse("catmull-rom");
    DerivativeSampler sampler(*grid, k);
    for (const Vec3d& ijk : {Vec3d(10, 11, 12), Vec3d(10.5, 11, 12), Vec3d(8, 9.25, 14.5)}) {
        const Derivatives d = sampler.atWorld(ijk);
        EXPECT_LT(frob(d.hessian - f.A) / frob(f.A), 1e-4) << ijk;
    }
    double worst = 0.0;
    forEachLeafDerivatives(
        *grid, k,
        [&](const FloatLeaf& leaf, const Derivatives* d) {
            for (openvdb::Index i = 0; i < FloatLeaf::SIZE; ++i) {
                const Coord ijk = leaf.offsetToGlobalCoord(i);
                const int r = k.voxelRadius();
                if (!openvdb::CoordBBox(Coord(r), Coord(23 - r)).isInside(ijk)) continue;
                worst = std::max(worst, frob(d[i].hessian - f.A) / frob(f.A));
            }
        },
        false);
    EXPECT_LT(worst, 1e-4) << "bulk Catmull-Rom Hessian";
}

// Copies of a sampler (one per thread) give the same answers as the original.
TEST(Derivatives, SamplerCopiesAgree) {
    auto grid = smoothField(setups()[3].xform);
    DerivativeSampler a(*grid, KernelSpec::parse("bspline"));
    const Vec3d p = grid->transform().indexToWorld(Vec3d(3.3, 4.4, 9.9));
    const Derivatives da = a.atWorld(p);
    DerivativeSampler b(a);
    const Derivatives db = b.atWorld(p);
    EXPECT_EQ(da.value, db.value);
    EXPECT_EQ(da.gradient, db.gradient);
    EXPECT_EQ(da.hessian, db.hessian);
    EXPECT_EQ(b.kernel(), a.kernel());
    EXPECT_EQ(&b.grid(), grid.get());
}

// Hessians are symmetric in world space under any linear transform.
TEST(Derivatives, HessianSymmetric) {
    for (const GridSetup& s : setups()) {
        auto grid = smoothField(s.xform);
        for (const KernelSpec& k : allKernels()) {
            DerivativeSampler sampler(*grid, k);
            const Derivatives d = sampler.atWorld(s.xform->indexToWorld(Vec3d(4.3, 4.6, 10.2)));
            const double scale = frob(d.hessian);
            EXPECT_LT(frob(d.hessian - d.hessian.transpose()), 1e-12 * (1.0 + scale))
                << s.name << " " << k.name();
        }
    }
}

}  // namespace
}  // namespace vdbhatch

namespace vdbhatch {
namespace {

/// f(w) = q(w) + (1/6) sum C_ijk p_i p_j p_k with p = w - o: a cubic whose third derivatives
/// are C everywhere (world units).
struct Cubic {
    Quadratic q;
    double C[3][3][3] = {};

    Cubic() {
        const double c[10] = {0.011, -0.007, 0.004, 0.009, -0.005,
                              0.003, -0.010, 0.006, 0.002, 0.008};
        int n = 0;
        for (int i = 0; i < 3; ++i)
            for (int j = i; j < 3; ++j)
                for (int k = j; k < 3; ++k, ++n) {
                    // Every permutation of (i, j, k) holds the same coefficient.
                    C[i][j][k] = C[i][k][j] = C[j][i][k] = C[j][k][i] = C[k][i][j] = C[k][j][i] =
                        c[n];
                }
    }
    double value(const Vec3d& w) const {
        const Vec3d p = w - q.origin;
        double cubic = 0.0;
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j)
                for (int k = 0; k < 3; ++k) cubic += C[i][j][k] * p[i] * p[j] * p[k];
        return q.value(w) + cubic / 6.0;
    }
};

// Third derivatives of a cubic, in world units, for every transform and every kernel that
// reproduces a cubic's third derivative pointwise (all but Catmull-Rom, TestKernel); the
// lower derivatives are atWorld's.
TEST(Derivatives, ThirdDerivativesOfACubic) {
    for (const GridSetup& s : setups()) {
        Cubic f;
        const Vec3d mid = Vec3d(s.lo.asVec3d()) + Vec3d(0.5 * (s.size - 1));
        f.q.origin = s.xform->indexToWorld(mid);
        const openvdb::CoordBBox box(s.lo, s.lo + Coord(s.size - 1));
        initialize();
        auto grid = openvdb::FloatGrid::create(0.0f);
        grid->setTransform(s.xform);
        auto acc = grid->getAccessor();
        for (auto it = box.begin(); it; ++it)
            acc.setValue(*it, static_cast<float>(f.value(s.xform->indexToWorld(*it))));
        double norm = 0.0;
        for (int i = 0; i < 27; ++i) norm += (&f.C[0][0][0])[i] * (&f.C[0][0][0])[i];
        norm = std::sqrt(norm);
        for (const KernelSpec& k : allKernels()) {
            if (k.type == KernelType::CatmullRom) continue;
            SCOPED_TRACE(s.name + " / " + k.name());
            DerivativeSampler sampler(*grid, k);
            const int half = k.taps() / 2;
            std::mt19937 rng(31u);
            std::uniform_real_distribution<double> uni(half - 1.0 + 1e-3,
                                                       s.size - 1 - half + 1.0 - 1e-3);
            double worst = 0.0, lower = 0.0;
            for (int n = 0; n < 40; ++n) {
                const Vec3d w =
                    s.xform->indexToWorld(s.lo.asVec3d() + Vec3d(uni(rng), uni(rng), uni(rng)));
                const Derivatives3 d3 = sampler.thirdAtWorld(w);
                double err = 0.0;
                for (int i = 0; i < 27; ++i) {
                    const double e = (&d3.third[0][0][0])[i] - (&f.C[0][0][0])[i];
                    err += e * e;
                }
                worst = std::max(worst, std::sqrt(err) / norm);
                const Derivatives d = sampler.atWorld(w);
                lower = std::max({lower, std::abs(d.value - d3.value) / (1.0 + std::abs(d.value)),
                                  (d.gradient - d3.gradient).length() / (1.0 + d.gradient.length()),
                                  frob(d.hessian - d3.hessian) / (1.0 + frob(d.hessian))});
            }
            report(s.name + " " + k.name() + " third", worst);
            // Float samples of values up to ~10 limit this (measured below 3e-3).
            EXPECT_LT(worst, 2e-2);
            EXPECT_LT(lower, 1e-9);
            // The directional form is the tensor contracted.
            const Vec3d a = Vec3d(0.3, -0.5, 0.8).unit();
            const Derivatives3 d3 = sampler.thirdAtWorld(f.q.origin);
            double expected = 0.0;
            for (int i = 0; i < 3; ++i)
                for (int j = 0; j < 3; ++j)
                    for (int l = 0; l < 3; ++l) expected += d3.third[i][j][l] * a[i] * a[j] * a[l];
            EXPECT_NEAR(d3.along(a), expected, 1e-12);
        }
    }
}

}  // namespace
}  // namespace vdbhatch
