#include <tbb/parallel_for.h>
#include <vdbhatch/draw/Contours.h>
#include <vdbhatch/geometry/MeshRegions.h>
#include <vdbhatch/util/Memory.h>

#include <cmath>

namespace vdbhatch {

std::vector<ContourLine> traceContours(const openvdb::FloatGrid& surface, double iso,
                                       Polarity polarity, const DerivativeSampler& prototype,
                                       const openvdb::Vec3d& eye, ContourStats* stats, Ranks* ranks,
                                       int regionLog2, const RegionZeroSet::Keep& keep,
                                       std::size_t memoryLimit) {
    const MeshRegions regions(surface, iso, regionLog2);
    // Before any region, for the largest; then for each as it comes, beside what the zero set
    // holds by then.
    const auto checkRegion = [&](std::size_t triangles) {
        checkRoomFor(memoryLimit, "the drawing's contours", "one region's surface mesh",
                     triangles * kContourBytesPerTriangle);
    };
    checkRegion(regions.largestTriangles());
    const float outward = polarity == Polarity::Density ? -1.f : 1.f;
    RegionZeroSet zeros(keep);
    ContourStats counted;
    // Region by region, each rank its share: the mesh of one region at a time, n.v at its
    // points with the outward normal of the kernel's gradient, and the zero set's segments.
    const auto [first, last] = ownShare(ranks, regions.size());
    for (std::size_t ri = first; ri != last; ++ri) {
        checkRegion(regions.estimatedTriangles(ri));
        const SurfaceMesh mesh = regions.mesh(ri);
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
        zeros.finishRegion();
        counted.meshFaces += mesh.triangles.size();
    }
    if (ranks && ranks->size() > 1) {
        zeros.gather(*ranks);
        std::vector<std::size_t> faces(std::size_t(ranks->size()));  // one share per rank
        faces[std::size_t(ranks->rank())] = counted.meshFaces;
        gatherShares(*ranks, faces);
        counted.meshFaces = 0;
        for (std::size_t f : faces) counted.meshFaces += f;
    }
    counted.segments = zeros.segmentCount();
    if (stats) *stats = counted;
    checkRoomFor(memoryLimit, "the drawing's contours", "chaining the contours",
                 zeros.curvesBytes());
    return zeros.curves();
}

}  // namespace vdbhatch
