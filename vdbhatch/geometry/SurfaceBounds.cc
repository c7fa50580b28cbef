#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>
#include <vdbhatch/geometry/SurfaceBounds.h>

#include <vector>

namespace vdbhatch {

namespace {

using Leaf = openvdb::FloatTree::LeafNodeType;

constexpr openvdb::Index kStride[3] = {64, 8, 1};  // offset steps along x, y, z in a leaf

/// Expands @a box by the voxels at either end of each crossed edge from @a leaf: inside it,
/// and out through its faces. An edge between two leaves is looked at from the lower leaf
/// only; an edge into a tile from both sides' leaf.
void crossedInLeaf(const Leaf& leaf, double iso,
                   openvdb::tree::ValueAccessor<const openvdb::FloatTree>& acc,
                   openvdb::CoordBBox& box) {
    const openvdb::Coord origin = leaf.origin();
    const float* v = leaf.buffer().data();
    bool below[Leaf::SIZE];
    bool anyBelow = false, allBelow = true;
    for (openvdb::Index n = 0; n < Leaf::SIZE; ++n) {
        below[n] = double(v[n]) < iso;
        anyBelow |= below[n];
        allBelow &= below[n];
    }
    auto mark = [&](openvdb::Index n, int axis, int step) {
        const openvdb::Coord p = origin + Leaf::offsetToLocalCoord(n);
        openvdb::Coord q = p;
        q[axis] += step;
        box.expand(p);
        box.expand(q);
    };
    if (anyBelow && !allBelow) {
        for (openvdb::Index n = 0; n < Leaf::SIZE; ++n) {
            const openvdb::Coord c = Leaf::offsetToLocalCoord(n);
            for (int axis = 0; axis < 3; ++axis) {
                if (c[axis] < 7 && below[n] != below[n + kStride[axis]]) mark(n, axis, 1);
            }
        }
    }
    for (int axis = 0; axis < 3; ++axis) {
        for (const int step : {1, -1}) {
            openvdb::Coord next = origin;
            next[axis] += 8 * step;
            const Leaf* other = acc.probeConstLeaf(next);
            if (other && step < 0) continue;  // the lower leaf looks at this face
            const float tile = other ? 0.f : acc.getValue(next);
            if (!other && (double(tile) < iso ? allBelow : !anyBelow)) continue;
            const int face = step > 0 ? 7 : 0, across = step > 0 ? 0 : 7;
            const int a = (axis + 1) % 3, b = (axis + 2) % 3;
            for (int i = 0; i < 8; ++i) {
                for (int j = 0; j < 8; ++j) {
                    openvdb::Coord c, d;
                    c[axis] = face;
                    d[axis] = across;
                    c[a] = d[a] = i;
                    c[b] = d[b] = j;
                    const openvdb::Index n = Leaf::coordToOffset(c);
                    const float w = other ? other->getValue(Leaf::coordToOffset(d)) : tile;
                    if (below[n] != (double(w) < iso)) mark(n, axis, step);
                }
            }
        }
    }
}

}  // namespace

openvdb::CoordBBox isoSurfaceVoxels(const openvdb::FloatGrid& grid, double iso) {
    const openvdb::FloatTree& tree = grid.tree();
    std::vector<const Leaf*> leaves;
    leaves.reserve(tree.leafCount());
    for (auto it = tree.cbeginLeaf(); it; ++it) leaves.push_back(it.getLeaf());
    openvdb::CoordBBox box = tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, leaves.size(), 16), openvdb::CoordBBox(),
        [&](const tbb::blocked_range<std::size_t>& r, openvdb::CoordBBox b) {
            openvdb::tree::ValueAccessor<const openvdb::FloatTree> acc(tree);
            for (std::size_t i = r.begin(); i != r.end(); ++i)
                crossedInLeaf(*leaves[i], iso, acc, b);
            return b;
        },
        [](openvdb::CoordBBox a, const openvdb::CoordBBox& b) {
            a.expand(b);
            return a;
        });
    const bool backgroundBelow = double(tree.background()) < iso;
    auto it = tree.cbeginValueOn();
    it.setMaxDepth(openvdb::FloatTree::ValueOnCIter::LEAF_DEPTH - 1);  // tiles only
    for (; it; ++it) {
        if ((double(*it) < iso) != backgroundBelow) {
            openvdb::CoordBBox tile;
            it.getBoundingBox(tile);
            box.expand(tile);
        }
    }
    return box;
}

openvdb::BBoxd worldBounds(const openvdb::FloatGrid& grid, const openvdb::CoordBBox& box) {
    openvdb::BBoxd world;
    if (box.empty()) return world;
    const openvdb::Coord lo = box.min(), hi = box.max();
    for (int c = 0; c < 8; ++c) {
        const openvdb::Vec3d p((c & 1) ? hi.x() : lo.x(), (c & 2) ? hi.y() : lo.y(),
                               (c & 4) ? hi.z() : lo.z());
        world.expand(grid.indexToWorld(p));
    }
    return world;
}

}  // namespace vdbhatch
