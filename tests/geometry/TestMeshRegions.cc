// The iso-surface meshed region by region is the whole mesh cut into parts, face for face and
// point for point, and the zero set chained across the parts does not depend on the cut.
#include <gtest/gtest.h>
#include <vdbhatch/draw/Contours.h>
#include <vdbhatch/geometry/Derivatives.h>
#include <vdbhatch/geometry/MeshRegions.h>
#include <vdbhatch/geometry/Shapes.h>
#include <vdbhatch/geometry/SurfaceMesh.h>
#include <vdbhatch/util/Memory.h>

#include <algorithm>
#include <cstring>
#include <random>
#include <string>

#include "TestUtil.h"

using namespace vdbhatch;
using openvdb::Coord;
using openvdb::Vec3d;

namespace {

struct Scene {
    std::string name;
    openvdb::FloatGrid::Ptr surface;  ///< what is meshed
    openvdb::FloatGrid::Ptr grid;     ///< what the normals sample
    double iso;
    Polarity polarity;
};

/// A noisy ball's distance field, reconstructed in the band its surface can reach: leaves,
/// tiles on either side between them, and background, over several 16-voxel regions.
Scene noisyBand() {
    openvdb::initialize();
    auto grid = openvdb::FloatGrid::create(30.0f);
    auto acc = grid->getAccessor();
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(-1.5f, 1.5f);
    const openvdb::CoordBBox box(Coord(-20, -12, -20), Coord(59, 51, 35));
    for (auto it = box.begin(); it; ++it) {
        const Vec3d p = (*it).asVec3d() - Vec3d(20, 20, 8);
        acc.setValue(*it, static_cast<float>(p.length()) + u(rng));
    }
    const KernelSpec kernel = KernelSpec::parse("bspline");
    const openvdb::FloatGrid::Ptr surface =
        reconstructedSurface(*grid, kernel, surfaceBand(*grid, kernel, 17.0));
    return {"noisy band", surface, grid, 17.0, Polarity::LevelSet};
}

Shape torus(double major, double minor) {
    Shape t = Shape::parse("torus");
    t.major = major;
    t.minor = minor;
    return t;
}

/// A level-set torus beside active tiles of inside and outside values.
Scene tiledTorus() {
    auto grid = makeLevelSet(torus(20.0, 7.0));
    const float outside = grid->background();
    grid->tree().addTile(2, Coord(128, 0, 0), -outside, true);
    grid->tree().addTile(1, Coord(0, 0, 32), outside, true);
    return {"tiled torus", grid, grid, 0.0, Polarity::LevelSet};
}

Scene fogTorus() {
    auto grid = makeDensity8(torus(18.0, 6.0));
    return {"fog torus", grid, grid, 127.5, Polarity::Density};
}

PointKey key(const openvdb::Vec3s& p) {
    PointKey k;
    std::memcpy(k.data(), p.asPointer(), sizeof(k));
    return k;
}

using Face = std::array<PointKey, 3>;

std::vector<Face> faces(const SurfaceMesh& mesh) {
    std::vector<Face> out;
    for (const openvdb::Vec3I& t : mesh.triangles)
        out.push_back({key(mesh.points[t[0]]), key(mesh.points[t[1]]), key(mesh.points[t[2]])});
    return out;
}

}  // namespace

// Every triangle of meshIsoSurface comes out of exactly one region, corner for corner and bit
// for bit, for regions from a leaf's size up: what lets segments found in different regions
// meet at their shared edges.
TEST(MeshRegions, EveryFaceOfTheWholeMeshComesFromExactlyOneRegion) {
    for (const Scene& s : {noisyBand(), tiledTorus(), fogTorus()}) {
        std::vector<Face> whole = faces(meshIsoSurface(*s.surface, s.iso));
        ASSERT_GT(whole.size(), 1000u) << s.name;
        std::sort(whole.begin(), whole.end());
        for (int log2 : {3, 4, 7}) {
            SCOPED_TRACE(s.name + ", regions of 2^" + std::to_string(log2));
            const MeshRegions regions(*s.surface, s.iso, log2);
            std::vector<Face> parts;
            std::size_t largest = 0;
            for (std::size_t i = 0; i < regions.size(); ++i) {
                const SurfaceMesh mesh = regions.mesh(i);
                largest = std::max(largest, mesh.triangles.size());
                const std::vector<Face> f = faces(mesh);
                parts.insert(parts.end(), f.begin(), f.end());
            }
            std::sort(parts.begin(), parts.end());
            EXPECT_EQ(parts.size(), whole.size());
            EXPECT_TRUE(parts == whole);
            if (log2 < 7) {
                EXPECT_GT(regions.size(), 8u);
            }
            // The estimate a memory budget checks covers the largest region's faces.
            EXPECT_GE(double(regions.largestTriangles()), 0.9 * double(largest));
        }
    }
}

// Contours found region by region are the same curves, point for point, whatever the regions,
// and the segments the whole mesh gives.
TEST(MeshRegions, ContoursDoNotDependOnTheRegions) {
    const KernelSpec kernel = KernelSpec::parse("bspline");
    const Vec3d eye(150.0, -220.0, 90.0);
    for (const Scene& s : {noisyBand(), tiledTorus(), fogTorus()}) {
        SCOPED_TRACE(s.name);
        const DerivativeSampler normals(*s.grid, kernel);
        ContourStats big, small;
        const std::vector<ContourLine> a =
            traceContours(*s.surface, s.iso, s.polarity, normals, eye, &big, nullptr, 7);
        ASSERT_FALSE(a.empty());
        for (int log2 : {3, 4}) {
            const std::vector<ContourLine> b =
                traceContours(*s.surface, s.iso, s.polarity, normals, eye, &small, nullptr, log2);
            ASSERT_EQ(b.size(), a.size()) << log2;
            for (std::size_t i = 0; i < a.size(); ++i) {
                EXPECT_EQ(b[i].points, a[i].points) << log2 << " curve " << i;
                EXPECT_EQ(b[i].normals, a[i].normals) << log2 << " curve " << i;
                EXPECT_EQ(b[i].closed, a[i].closed) << log2 << " curve " << i;
            }
            EXPECT_EQ(small.meshFaces, big.meshFaces);
            EXPECT_EQ(small.segments, big.segments);
        }
        // Curves dropped as they close are the ones a filter afterwards drops.
        const RegionZeroSet::Keep longish = [](const MeshCurve& c) { return curveLength(c) > 6.0; };
        const std::vector<ContourLine> kept = traceContours(*s.surface, s.iso, s.polarity, normals,
                                                            eye, nullptr, nullptr, 4, longish);
        std::vector<ContourLine> filtered;
        for (const ContourLine& c : a)
            if (longish(c)) filtered.push_back(c);
        if (s.name == "noisy band") {
            EXPECT_LT(kept.size(), a.size());  // its noise has loops shorter than that
        }
        ASSERT_EQ(kept.size(), filtered.size());
        for (std::size_t i = 0; i < kept.size(); ++i) EXPECT_EQ(kept[i].points, filtered[i].points);
        // The whole mesh's zero set: as many segments, as long in all.
        const SurfaceMesh mesh = meshIsoSurface(*s.surface, s.iso);
        EXPECT_EQ(big.meshFaces, mesh.triangles.size());
        std::vector<openvdb::Vec3f> n(mesh.points.size());
        std::vector<float> g(mesh.points.size());
        DerivativeSampler sampler(normals);
        const float outward = s.polarity == Polarity::Density ? -1.f : 1.f;
        for (std::size_t i = 0; i < mesh.points.size(); ++i) {
            const Vec3d p(mesh.points[i]);
            const Vec3d grad = sampler.atWorld(p).gradient;
            n[i] = openvdb::Vec3f(outward * grad / grad.length());
            g[i] = float(Vec3d(n[i]).dot(eye - p) / (eye - p).length());
        }
        MeshZeroSet z(mesh, n);
        for (const openvdb::Vec3I& t : mesh.triangles)
            z.addTriangle(t[0], t[1], t[2], g[t[0]], g[t[1]], g[t[2]]);
        EXPECT_EQ(big.segments, z.segmentCount());
        double wholeLength = 0.0, regionLength = 0.0;
        for (const MeshCurve& c : z.curves()) wholeLength += curveLength(c);
        for (const MeshCurve& c : a) regionLength += curveLength(c);
        EXPECT_NEAR(regionLength, wholeLength, 1e-6 * wholeLength);
    }
}

// Under a memory limit the contours are refused before a region's mesh would take the process
// past it, and a limit with room gives the same curves as none.
TEST(MeshRegions, ContoursKeepToAMemoryLimitOrAreRefused) {
    const Scene s = noisyBand();
    const DerivativeSampler normals(*s.grid, KernelSpec::parse("bspline"));
    const Vec3d eye(150.0, -220.0, 90.0);
    const std::string message = test::errorMessage([&] {
        traceContours(*s.surface, s.iso, s.polarity, normals, eye, nullptr, nullptr, 4, {},
                      heldBytes() + 1024);
    });
    EXPECT_TRUE(test::contains(message, "is too small for the drawing's contours")) << message;
    const std::vector<ContourLine> free =
        traceContours(*s.surface, s.iso, s.polarity, normals, eye, nullptr, nullptr, 4);
    const std::vector<ContourLine> kept =
        traceContours(*s.surface, s.iso, s.polarity, normals, eye, nullptr, nullptr, 4, {},
                      std::size_t(64) << 30);
    ASSERT_EQ(kept.size(), free.size());
    for (std::size_t i = 0; i < kept.size(); ++i) EXPECT_EQ(kept[i].points, free[i].points);
}
