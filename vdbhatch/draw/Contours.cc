#include <tbb/parallel_for.h>
#include <vdbhatch/draw/Contours.h>
#include <vdbhatch/geometry/MeshRegions.h>

#include <cmath>

namespace vdbhatch {

std::vector<ContourLine> traceContours(const openvdb::FloatGrid& surface, double iso,
                                       Polarity polarity, const DerivativeSampler& prototype,
                                       const openvdb::Vec3d& eye, ContourStats* stats, Ranks* ranks,
                                       int regionLog2, const RegionZeroSet::Keep& keep,
                                       std::size_t memoryLimit) {
    const float outward = polarity == Polarity::Density ? -1.f : 1.f;
    // n.v at each point of a region's mesh, with the outward normal of the kernel's gradient.
    const AddRegion addRegion = [&](const SurfaceMesh& mesh, RegionZeroSet& zeros) {
        const std::vector<openvdb::Vec3s>& x = mesh.points;
        std::vector<openvdb::Vec3f> n(x.size());
        std::vector<float> g(x.size());
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, x.size(), 256),
                          [&](const auto& range) {
                              DerivativeSampler sampler(prototype);
                              for (std::size_t i = range.begin(); i != range.end(); ++i) {
                                  const openvdb::Vec3d p(x[i]);
                                  const openvdb::Vec3d grad = sampler.atWorld(p).gradient;
                                  const double l = grad.length();
                                  const openvdb::Vec3d v = eye - p;
                                  const double lv = v.length();
                                  if (!(l > 0.0) || !(lv > 0.0)) {
                                      g[i] = NAN;
                                      continue;
                                  }
                                  n[i] = openvdb::Vec3f(outward * grad / l);
                                  g[i] = float(openvdb::Vec3d(n[i]).dot(v) / lv);
                              }
                          });
        for (const openvdb::Vec3I& t : mesh.triangles)
            zeros.addTriangle(mesh, n, t[0], t[1], t[2], g[t[0]], g[t[1]], g[t[2]]);
    };
    RegionCurves found = zeroSetByRegion(MeshRegions(surface, iso, regionLog2), keep, addRegion,
                                         ranks, memoryLimit, "the drawing's contours");
    if (stats) *stats = found.counts;
    return std::move(found.curves);
}

}  // namespace vdbhatch
