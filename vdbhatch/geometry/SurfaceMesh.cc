#include <openvdb/tools/VolumeToMesh.h>
#include <openvdb/tree/LeafManager.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <vdbhatch/geometry/SurfaceMesh.h>

#include <cmath>

namespace vdbhatch {

SurfaceMesh meshIsoSurface(const openvdb::FloatGrid& surface, double iso) {
    SurfaceMesh mesh;
    std::vector<openvdb::Vec4I> quads;
    if (surface.tree().activeTileCount() == 0) {
        openvdb::tools::volumeToMesh(surface, mesh.points, mesh.triangles, quads, iso, 0.0);
    } else {
        const openvdb::FloatGrid::Ptr copy = surface.deepCopy();
        auto tile = copy->tree().beginValueOn();
        tile.setMaxDepth(tile.getLeafDepth() - 1);
        for (; tile; ++tile) tile.setActiveState(false);
        openvdb::tools::volumeToMesh(*copy, mesh.points, mesh.triangles, quads, iso, 0.0);
    }
    mesh.triangles.reserve(mesh.triangles.size() + 2 * quads.size());
    for (const openvdb::Vec4I& q : quads) {
        mesh.triangles.emplace_back(q[0], q[1], q[2]);
        mesh.triangles.emplace_back(q[0], q[2], q[3]);
    }
    return mesh;
}

std::size_t crossedEdges(const openvdb::FloatTree::LeafNodeType& leaf,
                         const openvdb::FloatGrid::ConstAccessor& acc, double iso) {
    using Leaf = openvdb::FloatTree::LeafNodeType;
    const float level = static_cast<float>(iso);
    constexpr openvdb::Index kStride[3] = {64, 8, 1};  // a step along x, y, z in a leaf
    std::size_t count = 0;
    const float* v = leaf.buffer().data();
    bool below = false, above = false;
    for (openvdb::Index i = 0; i < Leaf::SIZE; ++i) {
        below |= v[i] < level;
        above |= !(v[i] < level);
    }
    // Edges inside the leaf: only where its values reach across the level.
    if (below && above) {
        for (openvdb::Index i = 0; i < Leaf::SIZE; ++i) {
            const openvdb::Coord l = Leaf::offsetToLocalCoord(i);
            for (int a = 0; a < 3; ++a) {
                if (l[a] == 7) continue;
                count += (v[i] < level) != (v[i + kStride[a]] < level);
            }
        }
    }
    // Edges into the next leaf (or tile) along each axis, from the upper face.
    for (int a = 0; a < 3; ++a) {
        openvdb::Coord next = leaf.origin();
        next[a] += int(Leaf::DIM);
        const Leaf* beyond = acc.probeConstLeaf(next);
        const float tile = beyond ? 0.0f : acc.getValue(next);
        for (openvdb::Index i = 0; i < Leaf::SIZE; ++i) {
            const openvdb::Coord l = Leaf::offsetToLocalCoord(i);
            if (l[a] != 7) continue;
            const float w = beyond ? beyond->buffer().data()[i - 7 * kStride[a]] : tile;
            count += (v[i] < level) != (w < level);
        }
    }
    return count;
}

std::size_t estimateMeshTriangles(const openvdb::FloatGrid& surface, double iso) {
    using Tree = openvdb::FloatGrid::TreeType;
    openvdb::tree::LeafManager<const Tree> leaves(surface.tree());
    const std::size_t crossed = tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, leaves.leafCount()), std::size_t(0),
        [&](const tbb::blocked_range<std::size_t>& range, std::size_t count) {
            auto acc = surface.getConstAccessor();
            for (std::size_t li = range.begin(); li != range.end(); ++li)
                count += crossedEdges(leaves.leaf(li), acc, iso);
            return count;
        },
        std::plus<std::size_t>());
    return 2 * crossed;
}

void forEachPointCurvature(
    const SurfaceMesh& mesh, const DerivativeSampler& prototype, Polarity polarity,
    const CurvatureOptions& options, bool third,
    const std::function<void(std::size_t, const CurvatureSample&, const Derivatives3&)>& visit) {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, mesh.points.size(), 256),
                      [&](const auto& range) {
                          DerivativeSampler sampler(prototype);
                          Derivatives3 d;
                          for (std::size_t i = range.begin(); i != range.end(); ++i) {
                              const openvdb::Vec3d p(mesh.points[i]);
                              if (third)
                                  d = sampler.thirdAtWorld(p);
                              else
                                  static_cast<Derivatives&>(d) = sampler.atWorld(p);
                              visit(i, principalCurvatures(d, polarity, options), d);
                          }
                      });
}

double derivativeOnTriangle(const openvdb::Vec3d& xa, const openvdb::Vec3d& xb,
                            const openvdb::Vec3d& xc, double fa, double fb, double fc,
                            const openvdb::Vec3d& t) {
    const openvdb::Vec3d u = xb - xa, w = xc - xa;
    const double uu = u.dot(u), uw = u.dot(w), ww = w.dot(w);
    const double det = uu * ww - uw * uw;
    if (!(det > 0.0)) return 0.0;
    // The gradient in the plane, alpha u + beta w, has grad.u = fb - fa and grad.w = fc - fa.
    const double alpha = (ww * (fb - fa) - uw * (fc - fa)) / det;
    const double beta = (uu * (fc - fa) - uw * (fb - fa)) / det;
    return (alpha * u + beta * w).dot(t);
}

double curveLength(const MeshCurve& c) {
    double length = 0.0;
    for (std::size_t i = 1; i < c.points.size(); ++i)
        length += (c.points[i] - c.points[i - 1]).length();
    if (c.closed && c.points.size() > 2) length += (c.points.front() - c.points.back()).length();
    return length;
}

namespace {

std::uint64_t edgeKey(std::uint32_t a, std::uint32_t b) {
    if (a > b) std::swap(a, b);
    return std::uint64_t(a) << 32 | b;
}

}  // namespace

MeshZeroSet::MeshZeroSet(const SurfaceMesh& mesh, const std::vector<openvdb::Vec3f>& normals)
    : mMesh(mesh), mNormals(normals) {}

std::uint32_t MeshZeroSet::crossing(std::uint32_t a, std::uint32_t b, float ga, float gb) {
    const auto [it, fresh] = mPointOfEdge.try_emplace(edgeKey(a, b), std::uint32_t(mPoints.size()));
    if (fresh) {
        if (a > b) {  // the same point whichever triangle asks
            std::swap(a, b);
            std::swap(ga, gb);
        }
        mPoints.emplace_back();
        mPointNormals.emplace_back();
        zeroOnEdge(mMesh.points[a], mMesh.points[b], mNormals[a], mNormals[b], ga, gb,
                   mPoints.back(), mPointNormals.back());
    }
    return it->second;
}

bool crossTriangle(std::uint32_t a, std::uint32_t b, std::uint32_t c, float ga, float gb, float gc,
                   TriangleCrossing& out) {
    if (!std::isfinite(ga) || !std::isfinite(gb) || !std::isfinite(gc)) return false;
    const bool pa = ga >= 0.f, pb = gb >= 0.f, pc = gc >= 0.f;
    if (pa == pb && pb == pc) return false;
    // The odd corner out is shared by both crossing edges.
    out.odd = pa == pb ? c : (pa == pc ? b : a);
    out.go = out.odd == a ? ga : (out.odd == b ? gb : gc);
    out.u = out.odd == a ? b : a;
    out.v = out.odd == c ? b : c;
    out.gu = out.odd == a ? gb : ga;
    out.gv = out.odd == c ? gb : gc;
    return true;
}

void zeroOnEdge(const openvdb::Vec3s& xa, const openvdb::Vec3s& xb, const openvdb::Vec3f& na,
                const openvdb::Vec3f& nb, float ga, float gb, openvdb::Vec3d& point,
                openvdb::Vec3f& normal) {
    const double s = ga / (double(ga) - double(gb));
    const openvdb::Vec3d pa(xa), pb(xb);
    point = pa + s * (pb - pa);
    const openvdb::Vec3f m = na + float(s) * (nb - na);
    const float l = m.length();
    normal = l > 0.f ? m / l : na;
}

void MeshZeroSet::addTriangle(std::uint32_t a, std::uint32_t b, std::uint32_t c, float ga, float gb,
                              float gc) {
    TriangleCrossing x;
    if (!crossTriangle(a, b, c, ga, gb, gc, x)) return;
    mSegments.push_back({crossing(x.odd, x.u, x.go, x.gu), crossing(x.odd, x.v, x.go, x.gv)});
}

std::vector<SegmentChain> chainSegmentIndices(
    std::size_t pointCount, const std::vector<std::array<std::uint32_t, 2>>& segments) {
    std::vector<std::array<std::int64_t, 2>> link(pointCount, {-1, -1});  // segments at each point
    for (std::size_t s = 0; s < segments.size(); ++s) {
        for (std::uint32_t p : segments[s]) {
            auto& l = link[p];
            if (l[0] < 0)
                l[0] = std::int64_t(s);
            else if (l[1] < 0)
                l[1] = std::int64_t(s);
            // A third segment at a point (a non-manifold edge) starts a chain of its own.
        }
    }
    std::vector<char> used(segments.size(), 0);
    std::vector<SegmentChain> chains;
    auto walk = [&](std::size_t s0, std::uint32_t from) {
        SegmentChain chain;
        std::uint32_t p = from;
        chain.points.push_back(p);
        std::int64_t s = std::int64_t(s0);
        while (s >= 0 && !used[std::size_t(s)]) {
            used[std::size_t(s)] = 1;
            const auto& seg = segments[std::size_t(s)];
            p = seg[0] == p ? seg[1] : seg[0];
            chain.points.push_back(p);
            const auto& l = link[p];
            s = l[0] == s ? l[1] : (l[1] == s ? l[0] : -1);
        }
        if (p == from && chain.points.size() > 2) {
            chain.closed = true;
            chain.points.pop_back();
        }
        chains.push_back(std::move(chain));
    };
    for (std::size_t s = 0; s < segments.size(); ++s) {
        if (used[s]) continue;
        for (std::uint32_t p : segments[s]) {
            if (link[p][1] < 0 && !used[s]) walk(s, p);
        }
    }
    for (std::size_t s = 0; s < segments.size(); ++s) {
        if (!used[s]) walk(s, segments[s][0]);
    }
    return chains;
}

MeshCurve curveOf(const SegmentChain& chain, const std::vector<openvdb::Vec3d>& points,
                  const std::vector<openvdb::Vec3f>& normals) {
    MeshCurve curve;
    curve.closed = chain.closed;
    curve.points.reserve(chain.points.size());
    curve.normals.reserve(chain.points.size());
    for (std::uint32_t p : chain.points) {
        curve.points.push_back(points[p]);
        curve.normals.push_back(normals[p]);
    }
    return curve;
}

std::vector<MeshCurve> chainSegments(const std::vector<openvdb::Vec3d>& points,
                                     const std::vector<openvdb::Vec3f>& normals,
                                     const std::vector<std::array<std::uint32_t, 2>>& segments) {
    std::vector<MeshCurve> curves;
    for (const SegmentChain& chain : chainSegmentIndices(points.size(), segments))
        curves.push_back(curveOf(chain, points, normals));
    return curves;
}

}  // namespace vdbhatch
