#include <openvdb/tools/VolumeToMesh.h>
#include <openvdb/tree/LeafManager.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/parallel_sort.h>
#include <vdbhatch/geometry/MeshRegions.h>
#include <vdbhatch/util/Memory.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <unordered_map>

namespace vdbhatch {

using openvdb::Coord;
using FloatLeaf = openvdb::FloatTree::LeafNodeType;

namespace {

Coord regionOf(const Coord& voxel, int log2) {
    return Coord(voxel[0] >> log2, voxel[1] >> log2, voxel[2] >> log2);
}

/// Region @a r (2^@a log2 voxels a side) and one leaf around it.
openvdb::CoordBBox regionAround(const Coord& r, int log2) {
    const int edge = 1 << log2, leaf = int(FloatLeaf::DIM);
    const Coord lo(r[0] * edge - leaf, r[1] * edge - leaf, r[2] * edge - leaf);
    return openvdb::CoordBBox(lo, lo.offsetBy(edge + 2 * leaf - 1));
}

/// Calls @a visit(origin) for the leaf origins of region @a r and one leaf around it that lie
/// in @a nodes (leaf-aligned; everywhere else holds the background and no leaf).
template <typename Visit>
void forEachLeafAround(const Coord& r, int log2, const openvdb::CoordBBox& nodes, Visit&& visit) {
    openvdb::CoordBBox box = regionAround(r, log2);
    box.intersect(nodes);
    if (box.empty()) return;
    const int leaf = int(FloatLeaf::DIM);
    for (int x = box.min()[0]; x <= box.max()[0]; x += leaf)
        for (int y = box.min()[1]; y <= box.max()[1]; y += leaf)
            for (int z = box.min()[2]; z <= box.max()[2]; z += leaf) visit(Coord(x, y, z));
}

PointKey keyOf(const openvdb::Vec3s& p) {
    PointKey k;
    std::memcpy(k.data(), p.asPointer(), sizeof(k));
    return k;
}

}  // namespace

MeshRegions::MeshRegions(const openvdb::FloatGrid& surface, double iso, int log2Edge)
    : mSurface(surface), mIso(iso), mLog2(std::clamp(log2Edge, 3, kLargestLog2)) {
    std::vector<Coord> withLeaves;
    openvdb::CoordBBox leafBox;
    for (auto leaf = surface.tree().cbeginLeaf(); leaf; ++leaf) {
        withLeaves.push_back(regionOf(leaf->origin(), mLog2));
        leafBox.expand(leaf->getNodeBoundingBox());
    }
    // Where a region's copy and estimate look: the leaves, and the tiles of other values than
    // the background (a trimmed grid's; the copy keeps them). A small volume in a large
    // region would otherwise have every leaf position of 27 regions visited twice.
    mNodes = leafBox;
    auto tile = surface.tree().cbeginValueAll();
    tile.setMaxDepth(tile.getLeafDepth() - 1);
    for (; tile; ++tile) {
        if (*tile != surface.background()) mNodes.expand(tile.getBoundingBox());
    }
    std::sort(withLeaves.begin(), withLeaves.end());
    withLeaves.erase(std::unique(withLeaves.begin(), withLeaves.end()), withLeaves.end());
    // A face centres within a voxel of its grid edge, one of whose ends is a leaf's voxel.
    for (const Coord& r : withLeaves)
        for (int x = -1; x <= 1; ++x)
            for (int y = -1; y <= 1; ++y)
                for (int z = -1; z <= 1; ++z) mRegions.push_back(r + Coord(x, y, z));
    std::sort(mRegions.begin(), mRegions.end());
    mRegions.erase(std::unique(mRegions.begin(), mRegions.end()), mRegions.end());
    mTriangles = estimateTriangles();
    // Without active tiles, which meshIsoSurface meshes as inactive, a region whose copy
    // would hold every leaf is meshed from the surface itself, as the whole mesh is.
    if (surface.tree().activeTileCount() == 0) mLeafBox = leafBox;
}

std::size_t MeshRegions::largestTriangles() const {
    return mTriangles.empty() ? 0 : *std::max_element(mTriangles.begin(), mTriangles.end());
}

SurfaceMesh MeshRegions::mesh(std::size_t i) const {
    const Coord r = mRegions[i];
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> triangles;
    std::vector<openvdb::Vec4I> quads;
    // The region's leaves and tiles and one leaf around, as meshIsoSurface sees them (active
    // tiles meshed as inactive): every cell within a leaf of the region has its corners.
    if (!mLeafBox.empty() && regionAround(r, mLog2).isInside(mLeafBox)) {
        openvdb::tools::volumeToMesh(mSurface, points, triangles, quads, mIso, 0.0);
    } else {
        openvdb::FloatGrid::Ptr part = openvdb::FloatGrid::create(mSurface.background());
        part->setTransform(mSurface.transform().copy());
        part->setGridClass(mSurface.getGridClass());  // volumeToMesh winds level sets the other way
        const auto from = mSurface.getConstAccessor();
        auto into = part->getAccessor();
        forEachLeafAround(r, mLog2, mNodes, [&](const Coord& origin) {
            if (const FloatLeaf* leaf = from.probeConstLeaf(origin)) {
                into.addLeaf(new FloatLeaf(*leaf));
                return;
            }
            const float value = from.getValue(origin);
            if (value != mSurface.background()) into.addTile(1, origin, value, false);
        });
        openvdb::tools::volumeToMesh(*part, points, triangles, quads, mIso, 0.0);
    }

    // Keep the faces centred in the region, and the points they use.
    const openvdb::math::Transform& xform = mSurface.transform();
    auto ours = [&](std::initializer_list<openvdb::Index32> corners) {
        openvdb::Vec3d centroid(0.0);
        for (openvdb::Index32 c : corners) centroid += openvdb::Vec3d(points[c]);
        centroid /= double(corners.size());
        return regionOf(Coord::floor(xform.worldToIndex(centroid)), mLog2) == r;
    };
    SurfaceMesh mesh;
    std::vector<std::uint32_t> renumbered(points.size(), ~0u);
    auto point = [&](openvdb::Index32 p) {
        if (renumbered[p] == ~0u) {
            renumbered[p] = std::uint32_t(mesh.points.size());
            mesh.points.push_back(points[p]);
        }
        return renumbered[p];
    };
    // As meshIsoSurface orders them: the triangles volumeToMesh gives, then each quad split
    // along the diagonal from corner 0.
    for (const openvdb::Vec3I& t : triangles) {
        if (ours({t[0], t[1], t[2]}))
            mesh.triangles.emplace_back(point(t[0]), point(t[1]), point(t[2]));
    }
    for (const openvdb::Vec4I& q : quads) {
        if (!ours({q[0], q[1], q[2], q[3]})) continue;
        const std::uint32_t a = point(q[0]), b = point(q[1]), c = point(q[2]), d = point(q[3]);
        mesh.triangles.emplace_back(a, b, c);
        mesh.triangles.emplace_back(a, c, d);
    }
    return mesh;
}

std::vector<std::size_t> MeshRegions::estimateTriangles() const {
    using Tree = openvdb::FloatGrid::TreeType;
    // Each leaf's crossings once, then each region's sum over its leaves and the leaf around.
    openvdb::tree::LeafManager<const Tree> leaves(mSurface.tree());
    std::vector<std::uint32_t> crossed(leaves.leafCount());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.leafCount()),
                      [&](const auto& range) {
                          auto acc = mSurface.getConstAccessor();
                          for (std::size_t li = range.begin(); li != range.end(); ++li)
                              crossed[li] = std::uint32_t(crossedEdges(leaves.leaf(li), acc, mIso));
                      });
    std::unordered_map<Coord, std::uint32_t> byOrigin(leaves.leafCount());
    for (std::size_t li = 0; li < leaves.leafCount(); ++li)
        byOrigin.emplace(leaves.leaf(li).origin(), crossed[li]);
    std::vector<std::size_t> triangles(mRegions.size(), 0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, mRegions.size()), [&](const auto& range) {
        for (std::size_t i = range.begin(); i != range.end(); ++i) {
            forEachLeafAround(mRegions[i], mLog2, mNodes, [&](const Coord& origin) {
                const auto found = byOrigin.find(origin);
                if (found != byOrigin.end()) triangles[i] += 2 * std::size_t(found->second);
            });
        }
    });
    return triangles;
}

RegionZeroSet::Crossing RegionZeroSet::crossing(const SurfaceMesh& mesh,
                                                const std::vector<openvdb::Vec3f>& normals,
                                                std::uint32_t a, std::uint32_t b, float ga,
                                                float gb) {
    Crossing out;
    PointKey ka = keyOf(mesh.points[a]), kb = keyOf(mesh.points[b]);
    if (kb < ka) {  // the same point whichever region and triangle ask
        std::swap(a, b);
        std::swap(ga, gb);
        std::swap(ka, kb);
    }
    out.edge = {ka, kb};
    zeroOnEdge(mesh.points[a], mesh.points[b], normals[a], normals[b], ga, gb, out.point,
               out.normal);
    return out;
}

void RegionZeroSet::addTriangle(const SurfaceMesh& mesh, const std::vector<openvdb::Vec3f>& normals,
                                std::uint32_t a, std::uint32_t b, std::uint32_t c, float ga,
                                float gb, float gc) {
    TriangleCrossing x;
    if (!crossTriangle(a, b, c, ga, gb, gc, x)) return;
    mRegion.push_back({{crossing(mesh, normals, x.odd, x.u, x.go, x.gu),
                        crossing(mesh, normals, x.odd, x.v, x.go, x.gv)}});
    ++mSegmentCount;
}

namespace {

struct EdgeHash {
    std::size_t operator()(const std::array<PointKey, 2>& e) const {
        std::size_t h = 1469598103934665603ull;
        for (const PointKey& k : e)
            for (std::uint32_t w : k) h = (h ^ w) * 1099511628211ull;
        return h;
    }
};

/// @a points (indices into @a keys) of a loop from its least key, towards the lesser of
/// that point's neighbours; of an open chain, from its lesser end.
template <typename Key>
void startAtLeast(std::vector<std::uint32_t>& points, bool closed, const std::vector<Key>& keys) {
    const auto less = [&](std::uint32_t x, std::uint32_t y) { return keys[x] < keys[y]; };
    if (!closed) {
        if (less(points.back(), points.front())) std::reverse(points.begin(), points.end());
        return;
    }
    const std::size_t n = points.size();
    const std::size_t m =
        std::size_t(std::min_element(points.begin(), points.end(), less) - points.begin());
    std::rotate(points.begin(), points.begin() + std::ptrdiff_t(m), points.end());
    if (n > 2 && less(points[n - 1], points[1])) std::reverse(points.begin() + 1, points.end());
}

}  // namespace

std::vector<RegionZeroSet::KeyedCurve> RegionZeroSet::chain(const std::vector<Segment>& segments,
                                                            std::vector<Segment>* waiting) const {
    std::vector<const Crossing*> crossings;  // by point index
    std::vector<EdgeKey> keys;
    std::vector<std::array<std::uint32_t, 2>> indexed;
    indexed.reserve(segments.size());
    std::unordered_map<EdgeKey, std::uint32_t, EdgeHash> pointOfEdge(2 * segments.size());
    for (const Segment& segment : segments) {
        std::array<std::uint32_t, 2> seg;
        for (std::size_t e = 0; e < 2; ++e) {
            const Crossing& x = segment.ends[e];
            const auto [it, fresh] =
                pointOfEdge.try_emplace(x.edge, std::uint32_t(crossings.size()));
            if (fresh) {
                crossings.push_back(&x);
                keys.push_back(x.edge);
            }
            seg[e] = it->second;
        }
        indexed.push_back(seg);
    }
    std::vector<KeyedCurve> out;
    for (SegmentChain& c : chainSegmentIndices(crossings.size(), indexed)) {
        if (waiting && !c.closed) {
            for (std::size_t i = 1; i < c.points.size(); ++i)
                waiting->push_back({{*crossings[c.points[i - 1]], *crossings[c.points[i]]}});
            continue;
        }
        startAtLeast(c.points, c.closed, keys);
        KeyedCurve k;
        k.first = keys[c.points[0]];
        k.second = keys[c.points[c.points.size() > 1 ? 1 : 0]];
        k.curve.closed = c.closed;
        for (std::uint32_t p : c.points) {
            k.curve.points.push_back(crossings[p]->point);
            k.curve.normals.push_back(crossings[p]->normal);
        }
        if (!mKeep || mKeep(k.curve)) out.push_back(std::move(k));
    }
    return out;
}

void RegionZeroSet::finishRegion() {
    std::vector<KeyedCurve> loops = chain(mRegion, &mWaiting);
    std::move(loops.begin(), loops.end(), std::back_inserter(mDone));
    mRegion.clear();
}

void RegionZeroSet::gather(Ranks& ranks) {
    if (ranks.size() < 2) return;
    std::vector<unsigned char> mine;
    ByteWriter out(mine);
    out.put(mSegmentCount);
    out.putVector(mWaiting);
    out.put(mDone.size());
    for (const KeyedCurve& k : mDone) {
        out.put(k.first);
        out.put(k.second);
        out.put(k.curve.closed);
        out.putVector(k.curve.points);
        out.putVector(k.curve.normals);
    }
    gatherFromOthers(ranks, mine, [&](int, ByteReader& in) {
        mSegmentCount += in.get<std::size_t>();
        std::vector<Segment> waiting;
        in.getVector(waiting);
        mWaiting.insert(mWaiting.end(), waiting.begin(), waiting.end());
        const std::size_t done = in.get<std::size_t>();
        for (std::size_t i = 0; i < done; ++i) {
            KeyedCurve k;
            k.first = in.get<EdgeKey>();
            k.second = in.get<EdgeKey>();
            k.curve.closed = in.get<bool>();
            in.getVector(k.curve.points);
            in.getVector(k.curve.normals);
            mDone.push_back(std::move(k));
        }
    });
}

std::size_t RegionZeroSet::curvesBytes() const {
    // Per waiting segment: its crossings' keys and places, the index pair, about two hash
    // entries and the chain's index, and the point it becomes, with its normal. The loops
    // done are moved out, not copied. A reserve for the allocator besides.
    constexpr std::size_t kPerWaiting = 2 * (sizeof(EdgeKey) + sizeof(void*)) + 8 + 2 * 64 + 4 +
                                        sizeof(openvdb::Vec3d) + sizeof(openvdb::Vec3f);
    return mWaiting.size() * kPerWaiting + (std::size_t(16) << 20);
}

std::vector<MeshCurve> RegionZeroSet::takeCurves() {
    std::vector<KeyedCurve*> all;
    std::vector<KeyedCurve> rest = chain(mWaiting, nullptr);
    mWaiting = {};
    for (KeyedCurve& k : mDone) all.push_back(&k);
    for (KeyedCurve& k : rest) all.push_back(&k);
    // In the order of their keys, so that which region, thread or rank found a curve first
    // does not matter.
    std::sort(all.begin(), all.end(), [](const KeyedCurve* x, const KeyedCurve* y) {
        const std::size_t nx = x->curve.points.size(), ny = y->curve.points.size();
        return std::tie(x->first, x->second, x->curve.closed, nx) <
               std::tie(y->first, y->second, y->curve.closed, ny);
    });
    std::vector<MeshCurve> out;
    out.reserve(all.size());
    for (KeyedCurve* k : all) out.push_back(std::move(k->curve));
    mDone = {};
    return out;
}

std::vector<RegionCurves> zeroSetsByRegion(const MeshRegions& regions,
                                           std::vector<RegionZeroSet::Keep> keeps,
                                           const AddRegionToSets& addRegion, Ranks* ranks,
                                           std::size_t memoryLimit, const std::string& what) {
    // Before any region, for the largest; then for each as it comes, beside what the zero
    // sets hold by then.
    const auto checkRegion = [&](std::size_t triangles) {
        checkRoomFor(memoryLimit, what, "one region's surface mesh",
                     triangles * kContourBytesPerTriangle);
    };
    checkRegion(regions.largestTriangles());
    std::vector<RegionZeroSet> zeros;
    zeros.reserve(keeps.size());
    for (RegionZeroSet::Keep& keep : keeps) zeros.emplace_back(std::move(keep));
    std::size_t meshFaces = 0;
    const auto [first, last] = ownShare(ranks, regions.size());
    for (std::size_t ri = first; ri != last; ++ri) {
        checkRegion(regions.estimatedTriangles(ri));
        const SurfaceMesh mesh = regions.mesh(ri);
        addRegion(mesh, zeros);
        for (RegionZeroSet& z : zeros) z.finishRegion();
        meshFaces += mesh.triangles.size();
    }
    if (ranks && ranks->size() > 1) {
        for (RegionZeroSet& z : zeros) z.gather(*ranks);
        std::vector<std::size_t> faces(std::size_t(ranks->size()));  // one share per rank
        faces[std::size_t(ranks->rank())] = meshFaces;
        gatherShares(*ranks, faces);
        meshFaces = 0;
        for (const std::size_t f : faces) meshFaces += f;
    }
    std::vector<RegionCurves> found(zeros.size());
    for (std::size_t k = 0; k < zeros.size(); ++k) {
        found[k].counts.meshFaces = meshFaces;
        found[k].counts.segments = zeros[k].segmentCount();
        checkRoomFor(memoryLimit, what, "chaining the curves", zeros[k].curvesBytes());
        found[k].curves = zeros[k].takeCurves();
    }
    return found;
}

RegionCurves zeroSetByRegion(const MeshRegions& regions, RegionZeroSet::Keep keep,
                             const AddRegion& addRegion, Ranks* ranks, std::size_t memoryLimit,
                             const std::string& what) {
    std::vector<RegionZeroSet::Keep> keeps;
    keeps.push_back(std::move(keep));
    std::vector<RegionCurves> found = zeroSetsByRegion(
        regions, std::move(keeps),
        [&](const SurfaceMesh& mesh, std::vector<RegionZeroSet>& zeros) {
            addRegion(mesh, zeros.front());
        },
        ranks, memoryLimit, what);
    return std::move(found.front());
}

}  // namespace vdbhatch
