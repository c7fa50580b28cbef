// Bulk curvature at every active voxel equals the point path at the same voxels, and the
// statistics' magnitudes equal the derivative passes'.
#include <gtest/gtest.h>
#include <vdbhatch/geometry/BulkCurvature.h>
#include <vdbhatch/geometry/Shapes.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <thread>
#include <vector>

using namespace vdbhatch;
using openvdb::Coord;

TEST(TestBulkCurvature, MatchesPointSamplesAtActiveVoxels) {
    Shape torus = Shape::parse("torus");
    torus.major = 14.0;
    torus.minor = 6.0;
    for (const Volume& v : {Volume{makeLevelSet(torus), "ls", Polarity::LevelSet},
                            Volume{makeDensity8(torus), "fog", Polarity::Density}}) {
        for (const char* name : {"bspline", "gauss:1"}) {
            const KernelSpec k = KernelSpec::parse(name);
            const CurvatureOptions options = CurvatureOptions::forGrid(*v.grid);
            std::atomic<std::size_t> checked{0}, bad{0};
            forEachLeafCurvature(v, k, [&](const FloatLeaf& leaf, const CurvatureValues* c) {
                DerivativeSampler sampler(*v.grid, k);
                for (auto it = leaf.cbeginValueOn(); it; ++it) {
                    Derivatives d = sampler.atIndex(it.getCoord().asVec3d());
                    sampler.map().toWorld(d);
                    const CurvatureSample s = principalCurvatures(d, v.polarity, options);
                    const CurvatureValues& b = c[it.pos()];
                    // The trace form gets the half-difference from a difference of squares:
                    // at umbilics (k1 = k2) it is only good to sqrt(epsilon) of k.
                    const double tol = (s.flags & kUmbilic ? 1e-6 : 1e-9) * (1.0 + std::abs(s.k1));
                    if (b.flags != s.flags || std::abs(b.k1 - s.k1) > tol ||
                        std::abs(b.k2 - s.k2) > tol ||
                        std::abs(b.meanCurvature() - s.meanCurvature()) >
                            1e-9 * (1 + std::abs(s.k1))) {
                        ++bad;
                    }
                    ++checked;
                }
            });
            EXPECT_GT(checked.load(), 1000u) << name;
            // Voxels right at the umbilic tolerance may flip their flag between the solves.
            EXPECT_LE(bad.load(), checked.load() / 1000) << name;
        }
    }
}

// The statistics' magnitudes equal |gradient| and |mean curvature| of the derivative passes at
// every voxel of every leaf, active or not: on a level set and an 8-bit fog (whose plateaus
// beside the edges, in the Gaussian's tail, have gradients of 1e-6 of the range: a single-
// precision pass was off by half there), under a rotated anisotropic map, for six kernels.
TEST(TestBulkCurvature, MagnitudesMatchTheDerivativePasses) {
    Shape torus = Shape::parse("torus");
    torus.major = 10.0;
    torus.minor = 4.0;
    auto rotated = makeDensity8(torus)->deepCopy();
    auto map = openvdb::math::Transform::createLinearTransform(0.5);
    map->preScale(openvdb::Vec3d(1.0, 1.5, 0.75));
    map->postRotate(0.7, openvdb::math::X_AXIS);
    map->postRotate(-0.4, openvdb::math::Z_AXIS);
    rotated->setTransform(map);
    // A wide torus: runs of up to 13 leaves along x, past the ring of leaf columns a run
    // sweeps through.
    Shape wide = torus;
    wide.major = 40.0;
    wide.minor = 6.0;
    for (const Volume& v : {Volume{makeLevelSet(torus), "ls", Polarity::LevelSet},
                            Volume{makeDensity8(torus), "fog", Polarity::Density},
                            Volume{rotated, "rotated", Polarity::Density},
                            Volume{makeDensity8(wide), "wide", Polarity::Density}}) {
        // Each tap count the passes are compiled for (3, 5, 7), one taken at run time (gauss:2,
        // 15), and one whose block reaches two leaves on each side (gauss:3, 23).
        for (const char* name :
             {"central", "bspline", "bspline-qi", "gauss:1", "gauss:2", "gauss:3"}) {
            const KernelSpec k = KernelSpec::parse(name);
            const CurvatureOptions options = CurvatureOptions::forVolume(v);
            std::atomic<std::size_t> leaves{0}, bad{0}, curved{0};
            forEachLeafMagnitudes(v, k, [&](const FloatLeaf& leaf, const LeafMagnitudes& m) {
                BlockDerivatives block(*v.grid, k);
                std::vector<Derivatives> d(FloatLeaf::SIZE);
                block.compute(leaf.origin(), d.data());
                for (openvdb::Index i = 0; i < FloatLeaf::SIZE; ++i) {
                    const double g = d[i].gradient.length();
                    const double c = std::abs(
                        principalCurvatureValues(d[i], v.polarity, options).meanCurvature());
                    // Both in double; they add their products in different orders.
                    if (std::abs(m.gradient[i] - g) > 1e-6 * g + 1e-12 ||
                        std::abs(m.meanCurvature[i] - c) > 1e-6 * c + 1e-12) {
                        ++bad;
                    }
                    if (c > 0.0) ++curved;
                }
                ++leaves;
            });
            EXPECT_GT(leaves.load(), 10u) << v.name << " " << name;
            EXPECT_GT(curved.load(), 1000u) << v.name << " " << name;
            EXPECT_EQ(bad.load(), 0u) << v.name << " " << name;
        }
    }
}

// forEachLeafMagnitudes' promise to its callers: two leaves visited at once lie two or more
// leaves apart along some axis, so what only neighbours share can be merged without atomics
// (the statistics hierarchy does).
TEST(TestBulkCurvature, LeavesVisitedAtOnceLieTwoLeavesApart) {
    Shape torus = Shape::parse("torus");
    torus.major = 40.0;
    torus.minor = 12.0;
    const Volume v{makeDensity8(torus), "fog", Polarity::Density};
    std::mutex lock;
    std::vector<Coord> inFlight;
    std::size_t visited = 0, tooClose = 0;
    forEachLeafMagnitudes(
        v, KernelSpec::parse("central"), [&](const FloatLeaf& leaf, const LeafMagnitudes&) {
            const Coord o = leaf.origin();
            {
                std::lock_guard<std::mutex> hold(lock);
                for (const Coord& other : inFlight) {
                    const Coord d = o - other;
                    const int apart = std::max({std::abs(d[0]), std::abs(d[1]), std::abs(d[2])});
                    if (apart < 2 * int(FloatLeaf::DIM)) ++tooClose;
                }
                inFlight.push_back(o);
                ++visited;
            }
            std::this_thread::yield();  // overlap the visits
            std::lock_guard<std::mutex> hold(lock);
            inFlight.erase(std::find(inFlight.begin(), inFlight.end(), o));
        });
    EXPECT_EQ(visited, v.grid->tree().leafCount());
    EXPECT_EQ(tooClose, 0u);
}
