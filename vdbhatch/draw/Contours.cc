#include <openvdb/tools/VolumeToMesh.h>
#include <tbb/parallel_for.h>
#include <vdbhatch/draw/Contours.h>

#include <array>
#include <cmath>
#include <unordered_map>

namespace vdbhatch {

namespace {

std::uint64_t edgeKey(std::uint32_t a, std::uint32_t b) {
    if (a > b) std::swap(a, b);
    return std::uint64_t(a) << 32 | b;
}

/// Segments of the zero set, each joining the crossings on two mesh edges.
struct ZeroSet {
    std::vector<openvdb::Vec3d> points;
    std::vector<openvdb::Vec3f> normals;
    std::unordered_map<std::uint64_t, std::uint32_t> pointOfEdge;
    std::vector<std::array<std::uint32_t, 2>> segments;  // point indices

    std::uint32_t crossing(std::uint32_t a, std::uint32_t b, const std::vector<openvdb::Vec3s>& x,
                           const std::vector<openvdb::Vec3f>& n, const std::vector<float>& g) {
        const auto [it, fresh] =
            pointOfEdge.try_emplace(edgeKey(a, b), std::uint32_t(points.size()));
        if (fresh) {
            if (a > b) std::swap(a, b);  // the same point whichever triangle asks
            const double s = g[a] / (double(g[a]) - double(g[b]));
            points.push_back(openvdb::Vec3d(x[a]) +
                             s * (openvdb::Vec3d(x[b]) - openvdb::Vec3d(x[a])));
            openvdb::Vec3f m = n[a] + float(s) * (n[b] - n[a]);
            const float l = m.length();
            normals.push_back(l > 0.f ? m / l : n[a]);
        }
        return it->second;
    }

    void triangle(std::uint32_t a, std::uint32_t b, std::uint32_t c,
                  const std::vector<openvdb::Vec3s>& x, const std::vector<openvdb::Vec3f>& n,
                  const std::vector<float>& g) {
        if (!std::isfinite(g[a]) || !std::isfinite(g[b]) || !std::isfinite(g[c])) return;
        const bool pa = g[a] >= 0.f, pb = g[b] >= 0.f, pc = g[c] >= 0.f;
        if (pa == pb && pb == pc) return;
        // The odd vertex out is shared by both crossing edges.
        const std::uint32_t odd = pa == pb ? c : (pa == pc ? b : a);
        const std::uint32_t u = odd == a ? b : a, v = odd == c ? b : c;
        segments.push_back({crossing(odd, u, x, n, g), crossing(odd, v, x, n, g)});
    }
};

/// Chains segments that share a point into curves: open chains from their free ends first,
/// then the loops, each in the order its first segment was found.
std::vector<ContourLine> chain(const ZeroSet& z) {
    const std::size_t np = z.points.size();
    std::vector<std::array<std::int64_t, 2>> link(np, {-1, -1});  // segments at each point
    for (std::size_t s = 0; s < z.segments.size(); ++s) {
        for (std::uint32_t p : z.segments[s]) {
            auto& l = link[p];
            if (l[0] < 0)
                l[0] = std::int64_t(s);
            else if (l[1] < 0)
                l[1] = std::int64_t(s);
            // A third segment at a point (a non-manifold edge) starts a chain of its own.
        }
    }
    std::vector<char> used(z.segments.size(), 0);
    std::vector<ContourLine> lines;
    auto walk = [&](std::size_t s0, std::uint32_t from) {
        ContourLine line;
        std::uint32_t p = from;
        line.points.push_back(z.points[p]);
        line.normals.push_back(z.normals[p]);
        std::int64_t s = std::int64_t(s0);
        while (s >= 0 && !used[std::size_t(s)]) {
            used[std::size_t(s)] = 1;
            const auto& seg = z.segments[std::size_t(s)];
            p = seg[0] == p ? seg[1] : seg[0];
            line.points.push_back(z.points[p]);
            line.normals.push_back(z.normals[p]);
            const auto& l = link[p];
            s = l[0] == s ? l[1] : (l[1] == s ? l[0] : -1);
        }
        if (p == from && line.points.size() > 2) {
            line.closed = true;
            line.points.pop_back();
            line.normals.pop_back();
        }
        lines.push_back(std::move(line));
    };
    for (std::size_t s = 0; s < z.segments.size(); ++s) {
        if (used[s]) continue;
        for (std::uint32_t p : z.segments[s]) {
            if (link[p][1] < 0 && !used[s]) walk(s, p);
        }
    }
    for (std::size_t s = 0; s < z.segments.size(); ++s) {
        if (!used[s]) walk(s, z.segments[s][0]);
    }
    return lines;
}

/// The iso-surface mesh of @a surface's leaves. volumeToMesh meshes an active tile's faces
/// voxel by voxel (a root tile's six faces are 10^8 quads: over 10 GB; issue 18, row 7), and
/// they are flat walls whose only contours are their edges; so they are meshed from a copy
/// whose tiles are inactive. The tiles keep their values: where a leaf meets a tile the
/// leaf's side is meshed as before, and the work follows the leaves.
void meshLeaves(const openvdb::FloatGrid& surface, double iso, std::vector<openvdb::Vec3s>& x,
                std::vector<openvdb::Vec3I>& triangles, std::vector<openvdb::Vec4I>& quads) {
    if (surface.tree().activeTileCount() == 0) {
        openvdb::tools::volumeToMesh(surface, x, triangles, quads, iso, 0.0);
        return;
    }
    const openvdb::FloatGrid::Ptr copy = surface.deepCopy();
    auto tile = copy->tree().beginValueOn();
    tile.setMaxDepth(tile.getLeafDepth() - 1);
    for (; tile; ++tile) tile.setActiveState(false);
    openvdb::tools::volumeToMesh(*copy, x, triangles, quads, iso, 0.0);
}

}  // namespace

std::vector<ContourLine> traceContours(const openvdb::FloatGrid& surface, double iso,
                                       Polarity polarity, const DerivativeSampler& prototype,
                                       const openvdb::Vec3d& eye, ContourStats* stats) {
    std::vector<openvdb::Vec3s> x;
    std::vector<openvdb::Vec3I> triangles;
    std::vector<openvdb::Vec4I> quads;
    meshLeaves(surface, iso, x, triangles, quads);

    // n.v at every vertex, with the outward normal of the kernel's gradient.
    std::vector<openvdb::Vec3f> n(x.size());
    std::vector<float> g(x.size());
    const float outward = polarity == Polarity::Density ? -1.f : 1.f;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, x.size(), 256), [&](const auto& range) {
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

    ZeroSet z;
    for (const openvdb::Vec3I& t : triangles) z.triangle(t[0], t[1], t[2], x, n, g);
    for (const openvdb::Vec4I& q : quads) {
        z.triangle(q[0], q[1], q[2], x, n, g);
        z.triangle(q[0], q[2], q[3], x, n, g);
    }
    if (stats) {
        stats->meshVertices = x.size();
        stats->meshFaces = triangles.size() + quads.size();
        stats->segments = z.segments.size();
    }
    return chain(z);
}

}  // namespace vdbhatch
