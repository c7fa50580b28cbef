// Bulk curvature at every active voxel equals the point path at the same voxels.
#include <gtest/gtest.h>
#include <vdbhatch/geometry/BulkCurvature.h>
#include <vdbhatch/geometry/Shapes.h>

#include <atomic>
#include <cmath>

using namespace vdbhatch;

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
