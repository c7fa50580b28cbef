#include <tbb/parallel_for.h>
#include <vdbhatch/draw/SuggestiveContours.h>
#include <vdbhatch/geometry/Curvature.h>
#include <vdbhatch/geometry/MeshRegions.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace vdbhatch {

using openvdb::Vec3d;
using openvdb::Vec3f;

double radialCurvature(double k1, double k2, const Vec3d& e1, const Vec3d& e2, const Vec3d& normal,
                       const Vec3d& view) {
    const Vec3d w = view - view.dot(normal) * normal;
    const double w2 = w.lengthSqr();
    if (!(w2 > 1e-12)) return std::numeric_limits<double>::quiet_NaN();
    const double a = e1.dot(w), b = e2.dot(w);
    return (k1 * a * a + k2 * b * b) / w2;
}

namespace {

/// What a vertex brings: kr (NaN where undefined), the facing n.v, and w's unit direction.
struct VertexView {
    float kr = std::numeric_limits<float>::quiet_NaN(), facing = 0.f;
    Vec3f w{0.f};
};

}  // namespace

std::vector<MeshCurve> traceSuggestiveContours(const openvdb::FloatGrid& surface, double iso,
                                               Polarity polarity,
                                               const DerivativeSampler& prototype, const Vec3d& eye,
                                               const SuggestiveOptions& options,
                                               SuggestiveStats* stats, Ranks* ranks, int regionLog2,
                                               std::size_t memoryLimit) {
    const CurvatureOptions curvature = CurvatureOptions::forGrid(prototype.grid());
    const double voxel = prototype.map().minVoxelSize();
    const double minDerivative = options.minDerivative / (voxel * voxel);
    // kr at each point of a region's mesh, and the triangles where it crosses zero steeply
    // enough, facing the eye.
    const AddRegion addRegion = [&](const SurfaceMesh& mesh, RegionZeroSet& zeros) {
        std::vector<VertexView> at(mesh.points.size());
        std::vector<Vec3f> normals(mesh.points.size(), Vec3f(0, 0, 1));
        forEachPointCurvature(mesh, prototype, polarity, curvature, false,
                              [&](std::size_t i, const CurvatureSample& c, const Derivatives3&) {
                                  const Vec3d p(mesh.points[i]);
                                  Vec3d view = eye - p;
                                  const double l = view.length();
                                  if ((c.flags & (kNoGradient | kNonFinite)) || !(l > 0.0)) return;
                                  view /= l;
                                  normals[i] = Vec3f(c.normal);
                                  const Vec3d w = view - view.dot(c.normal) * c.normal;
                                  const double wl = w.length();
                                  const double kr =
                                      radialCurvature(c.k1, c.k2, c.e1, c.e2, c.normal, view);
                                  if (!std::isfinite(kr) || !(wl > 0.0)) return;
                                  at[i] = {float(kr), float(view.dot(c.normal)), Vec3f(w / wl)};
                              });
        for (const openvdb::Vec3I& t : mesh.triangles) {
            const VertexView &a = at[t[0]], &b = at[t[1]], &c = at[t[2]];
            if (std::isnan(a.kr) || std::isnan(b.kr) || std::isnan(c.kr)) continue;
            if (a.facing <= options.minFacing || b.facing <= options.minFacing ||
                c.facing <= options.minFacing)
                continue;
            if ((a.kr >= 0.f) == (b.kr >= 0.f) && (b.kr >= 0.f) == (c.kr >= 0.f)) continue;
            Vec3d w = Vec3d(a.w) + Vec3d(b.w) + Vec3d(c.w);
            if (!(w.length() > 0.0)) continue;
            w.normalize();
            const double slope =
                derivativeOnTriangle(Vec3d(mesh.points[t[0]]), Vec3d(mesh.points[t[1]]),
                                     Vec3d(mesh.points[t[2]]), a.kr, b.kr, c.kr, w);
            if (!(slope >= minDerivative)) continue;
            zeros.addTriangle(mesh, normals, t[0], t[1], t[2], a.kr, b.kr, c.kr);
        }
    };
    const double shortest = options.minLengthVoxels * voxel;
    RegionCurves found = zeroSetByRegion(
        MeshRegions(surface, iso, regionLog2),
        [&](const MeshCurve& c) { return curveLength(c) >= shortest; }, addRegion, ranks,
        memoryLimit, "the drawing's suggestive contours");
    if (stats) *stats = found.counts;
    return std::move(found.curves);
}

}  // namespace vdbhatch
