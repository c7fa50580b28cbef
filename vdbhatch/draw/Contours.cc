#include <tbb/parallel_for.h>
#include <vdbhatch/draw/Contours.h>

#include <cmath>

namespace vdbhatch {

std::vector<ContourLine> traceContours(const openvdb::FloatGrid& surface, double iso,
                                       Polarity polarity, const DerivativeSampler& prototype,
                                       const openvdb::Vec3d& eye, ContourStats* stats,
                                       Ranks* ranks) {
    const SurfaceMesh mesh = meshIsoSurface(surface, iso);
    const std::vector<openvdb::Vec3s>& x = mesh.points;

    // n.v at every vertex, with the outward normal of the kernel's gradient; under ranks,
    // at this rank's share of the vertices, then gathered.
    std::vector<openvdb::Vec3f> n(x.size());
    std::vector<float> g(x.size());
    const float outward = polarity == Polarity::Density ? -1.f : 1.f;
    const auto [first, last] = ownShare(ranks, x.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(first, last, 256), [&](const auto& range) {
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
    if (ranks && ranks->size() > 1) gatherShares(*ranks, n, g);

    MeshZeroSet z(mesh, n);
    for (const openvdb::Vec3I& t : mesh.triangles)
        z.addTriangle(t[0], t[1], t[2], g[t[0]], g[t[1]], g[t[2]]);
    if (stats) {
        stats->meshVertices = x.size();
        stats->meshFaces = mesh.triangles.size();
        stats->segments = z.segmentCount();
    }
    return z.curves();
}

}  // namespace vdbhatch
