#include <openvdb/tree/LeafManager.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>
#include <vdbhatch/geometry/BulkCurvature.h>
#include <vdbhatch/geometry/Curvature.h>
#include <vdbhatch/geometry/Derivatives.h>
#include <vdbhatch/hierarchy/StatisticsHierarchy.h>
#include <vdbhatch/util/Clones.h>
#include <vdbhatch/util/LargeArray.h>
#include <vdbhatch/util/Memory.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <numeric>
#include <vector>

namespace vdbhatch {

using openvdb::Coord;

Quantizer::Quantizer(double lo_, double hi_) : lo(lo_) {
    const double span = hi_ - lo_;
    step = span > 0.0 && std::isfinite(span) ? span / 255.0 : 1.0;
}

namespace {

/// Quantizer::up (Up) or down of @a n values, 64 at a time (Quantizer's array overloads).
template <bool Up>
inline __attribute__((always_inline)) void quantize(const Quantizer& q, const double* v,
                                                    std::uint8_t* out, std::size_t n) {
    constexpr std::size_t kChunk = 64;
    double at[kChunk];
    for (std::size_t first = 0; first < n; first += kChunk) {
        const std::size_t count = std::min(kChunk, n - first);
        for (std::size_t i = 0; i < count; ++i) {
            const double t = (v[first + i] - q.lo) / q.step;
            at[i] = std::clamp(Up ? std::ceil(t) : std::floor(t), 0.0, 255.0);
        }
        for (std::size_t i = 0; i < count; ++i) {
            const double value = v[first + i];
            std::uint8_t r = static_cast<std::uint8_t>(at[i]);
            if constexpr (Up) {
                while (r < 255 && q.decode(r) < value) ++r;
            } else {
                while (r > 0 && q.decode(r) > value) --r;  // (value - lo) / step rounded
            }
            out[first + i] = r;
        }
    }
}

// Cloned: the baseline x86-64 has no instruction for floor and ceil (SSE4.1's round), so
// there each is a call into libm.
VDBHATCH_HOT_CLONES void quantizeDown(const Quantizer& q, const double* v, std::uint8_t* out,
                                      std::size_t n) {
    quantize<false>(q, v, out, n);
}

VDBHATCH_HOT_CLONES void quantizeUp(const Quantizer& q, const double* v, std::uint8_t* out,
                                    std::size_t n) {
    quantize<true>(q, v, out, n);
}

}  // namespace

void Quantizer::down(const double* v, std::uint8_t* out, std::size_t n) const {
    quantizeDown(*this, v, out, n);
}

void Quantizer::up(const double* v, std::uint8_t* out, std::size_t n) const {
    quantizeUp(*this, v, out, n);
}

std::uint8_t Quantizer::down(double v) const {
    std::uint8_t r;
    down(&v, &r, 1);
    return r;
}

std::uint8_t Quantizer::up(double v) const {
    std::uint8_t r;
    up(&v, &r, 1);
    return r;
}

std::uint32_t StatisticsHierarchy::merge(std::uint32_t a, std::uint32_t b) {
    auto byte = [](std::uint32_t v, int i) { return std::uint8_t(v >> (8 * i)); };
    return pack(std::min(byte(a, 0), byte(b, 0)), std::max(byte(a, 1), byte(b, 1)),
                std::max(byte(a, 2), byte(b, 2)), std::max(byte(a, 3), byte(b, 3)));
}

RegionStats StatisticsHierarchy::decode(std::uint32_t p) const {
    RegionStats s;
    s.minValue = mValue.decode(std::uint8_t(p));
    s.maxValue = mValue.decode(std::uint8_t(p >> 8));
    s.maxGradient = mGradient.decode(std::uint8_t(p >> 16));
    s.maxMeanCurvature = mCurvature.decode(std::uint8_t(p >> 24));
    return s;
}

bool StatisticsHierarchy::packedRegion(int l, const Coord& r, std::uint32_t& out) const {
    return l >= 1 && l <= levelCount() && level(l).tree().probeValue(r, out);
}

bool StatisticsHierarchy::region(int l, const Coord& r, RegionStats& out) const {
    std::uint32_t v = 0;
    if (!packedRegion(l, r, v)) return false;
    out = decode(v);
    return true;
}

std::size_t StatisticsHierarchy::memoryBytes() const {
    std::size_t bytes = 0;
    for (const auto& g : mLevels) bytes += g->tree().memUsage();
    return bytes;
}

namespace {

/// Regions of level 1 (2x2x2 cells) that hold a voxel of one input leaf: a leaf at origin o
/// (a multiple of 8) touches regions o/2 - 1 .. o/2 + 3 along each axis, which span up to
/// three of the hierarchy's 4-region leaves.
constexpr int kSpan = 5;
constexpr int kRegions = kSpan * kSpan * kSpan;

/// One input leaf's statistics of the level-1 regions it touches, before they are merged.
struct Partial {
    std::array<float, kRegions> lo, hi, grad, curv;
};

/// A float as an unsigned key in the same order (-0 below +0, infinities at the ends), so
/// that integer minima and maxima merge floats.
std::uint32_t orderKey(float f) {
    std::uint32_t b;
    std::memcpy(&b, &f, sizeof(b));
    return (b & 0x80000000u) ? ~b : b | 0x80000000u;
}

float fromOrderKey(std::uint32_t k) {
    const std::uint32_t b = (k & 0x80000000u) ? k & 0x7fffffffu : ~k;
    float f;
    std::memcpy(&f, &b, sizeof(f));
    return f;
}

/// The largest magnitudes of the 4^3 level-1 regions of one hierarchy leaf (by its linear
/// offset) while a one-pass build reads the input leaves: each input leaf merges its regions
/// into the (up to 8) hierarchy leaves they fall in, so the build holds 512 bytes per
/// hierarchy leaf rather than 2 KB per input leaf until the end. The value bounds need no
/// accumulator: their quantizer is known before the pass (the leaves' values and the tiles),
/// so they merge as bytes straight into the level, as in two passes. No two leaves that share
/// a hierarchy leaf are visited at once (forEachLeafMagnitudes' phases), so the merges need
/// no atomics (a lock cmpxchg per statistic was a tenth of the build on foot at 512^3);
/// maxima are exact, so the result is the same in any order. Values are kept as order keys,
/// as the atomic version kept them, so -0 and +0 merge as before.
struct MagnitudeAccumulator {
    std::array<std::uint32_t, 64> grad, curv;

    /// Nothing merged yet. (Trivial to construct: the accumulators are a large array, reset
    /// in parallel.)
    void reset() {
        grad.fill(orderKey(0.0f));
        curv.fill(orderKey(0.0f));
    }
    void merge(openvdb::Index i, float gradient, float curvature) {
        grad[i] = std::max(grad[i], orderKey(gradient));
        curv[i] = std::max(curv[i], orderKey(curvature));
    }
};

int regionIndex(int x, int y, int z) { return (x * kSpan + y) * kSpan + z; }

/// The first level-1 region an input leaf at @a origin touches (origin / 2 - 1 per axis).
Coord firstRegion(const Coord& origin) {
    return Coord(origin[0] / 2 - 1, origin[1] / 2 - 1, origin[2] / 2 - 1);
}

/// One leaf's value extremes per voxel (by linear offset, x * 64 + y * 8 + z), before
/// reduction; the magnitudes are reduced from forEachLeafMagnitudes' arrays as they come.
struct VoxelRange {
    alignas(32) std::array<float, 512> lo, hi;
};

/// Reduces @a count lines of 8 slices (slice s of line l at in[(l * 8 + s) * width], its
/// @a width values contiguous) to the 5 regions along the slices' axis, into
/// out[(l * 5 + r) * width]: region r holds slices 2r - 2 .. 2r, clipped to the leaf (voxel
/// v lies in region v / 2 + 1 and, when v is even, in region v / 2 too). Each slice is a run
/// of @a width values, so the comparisons run across it as vectors.
template <int Width, typename Op>
inline void reduceSlices(const float* in, int count, float* out, Op op) {
    for (int l = 0; l < count; ++l, in += 8 * Width, out += kSpan * Width) {
        for (int i = 0; i < Width; ++i) {
            const float* v = in + i;
            const float p12 = op(v[Width], v[2 * Width]), p34 = op(v[3 * Width], v[4 * Width]);
            const float p56 = op(v[5 * Width], v[6 * Width]);
            out[i] = v[0];
            out[Width + i] = op(v[0], p12);
            out[2 * Width + i] = op(v[2 * Width], p34);
            out[3 * Width + i] = op(v[4 * Width], p56);
            out[4 * Width + i] = op(v[6 * Width], v[7 * Width]);
        }
    }
}

/// One statistic of the leaf's 8^3 voxels reduced to its 5^3 regions, in regionIndex order:
/// x (planes of 64), then y (rows of 8), then z within each row. Minima and maxima are exact,
/// so the order of the comparisons changes nothing.
template <typename Op>
void reduceStatistic(const float* voxels, std::array<float, kRegions>& out, Op op) {
    alignas(32) float planes[kSpan * 64];
    alignas(32) float rows[kSpan * kSpan * 8];
    reduceSlices<64>(voxels, 1, planes, op);               // rx, y, z
    reduceSlices<8>(planes, kSpan, rows, op);              // rx, ry, z
    reduceSlices<1>(rows, kSpan * kSpan, out.data(), op);  // rx, ry, rz
}

void reduceToRegions(const VoxelRange& range, const LeafMagnitudes& m, Partial& out) {
    const auto smaller = [](float x, float y) { return std::min(x, y); };
    const auto larger = [](float x, float y) { return std::max(x, y); };
    reduceStatistic(range.lo.data(), out.lo, smaller);
    reduceStatistic(range.hi.data(), out.hi, larger);
    reduceStatistic(m.gradient, out.grad, larger);
    reduceStatistic(m.meanCurvature, out.curv, larger);
}

/// Calls @a visit with the box of each active tile of @a tree, at the root and the internal
/// level. Not through a tree value iterator: it asks the root's table for its position at
/// every step (std::distance over a std::map), which made the walk quadratic in the root's
/// entries, and a level of this tree's small nodes has thousands (the 100M-voxel torus spent
/// 30% of `stats` there).
template <typename Visit>
void forEachActiveTile(const StatisticsHierarchy::PackedTree& tree, Visit&& visit) {
    using Root = StatisticsHierarchy::PackedTree::RootNodeType;
    using Internal = Root::ChildNodeType;
    using Leaf = Internal::ChildNodeType;
    const Root& root = tree.root();
    for (auto tile = root.cbeginValueOn(); tile; ++tile)
        visit(openvdb::CoordBBox::createCube(tile.getCoord(), Internal::DIM));
    for (auto node = root.cbeginChildOn(); node; ++node)
        for (auto tile = node->cbeginValueOn(); tile; ++tile)
            visit(openvdb::CoordBBox::createCube(tile.getCoord(), Leaf::DIM));
}

/// The level above @a child: each region the merge of its (up to 8) children. In parallel over
/// the parent's leaves, each reading its children through an accessor, so a child that a
/// prune made part of a tile counts at every voxel of the tile.
StatisticsHierarchy::PackedGrid::Ptr coarserLevel(const StatisticsHierarchy::PackedGrid& child) {
    using PackedTree = StatisticsHierarchy::PackedTree;
    using PackedLeaf = PackedTree::LeafNodeType;
    auto parent = StatisticsHierarchy::PackedGrid::create(0u);
    {
        auto acc = parent->getAccessor();
        auto half = [](const Coord& c) { return Coord(c[0] >> 1, c[1] >> 1, c[2] >> 1); };
        for (auto it = child.tree().cbeginLeaf(); it; ++it) acc.touchLeaf(half(it->origin()));
        forEachActiveTile(child.tree(), [&](const openvdb::CoordBBox& box) {
            const Coord lo = half(box.min()), hi = half(box.max());
            for (int x = lo[0]; x <= hi[0]; x += PackedLeaf::DIM)
                for (int y = lo[1]; y <= hi[1]; y += PackedLeaf::DIM)
                    for (int z = lo[2]; z <= hi[2]; z += PackedLeaf::DIM)
                        acc.touchLeaf(Coord(x, y, z));
        });
    }
    openvdb::tree::LeafManager<PackedTree> leaves(parent->tree());
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, leaves.leafCount()), [&](const auto& range) {
            auto below = child.getConstAccessor();
            for (std::size_t li = range.begin(); li != range.end(); ++li) {
                PackedLeaf& leaf = leaves.leaf(li);
                // The parent leaf's 4^3 regions have the 8^3 below: the 2x2x2 child leaves at twice
                // its origin, each a leaf, or inside a tile (one value, on or off), looked up once.
                const PackedLeaf* kids[2][2][2];
                std::uint32_t tileValue[2][2][2];
                bool tileOn[2][2][2];
                for (int c = 0; c < 8; ++c) {
                    const Coord o(2 * leaf.origin()[0] + PackedLeaf::DIM * (c >> 2),
                                  2 * leaf.origin()[1] + PackedLeaf::DIM * ((c >> 1) & 1),
                                  2 * leaf.origin()[2] + PackedLeaf::DIM * (c & 1));
                    const int x = c >> 2, y = (c >> 1) & 1, z = c & 1;
                    kids[x][y][z] = below.probeConstLeaf(o);
                    tileOn[x][y][z] = !kids[x][y][z] && below.probeValue(o, tileValue[x][y][z]);
                }
                for (openvdb::Index i = 0; i < PackedLeaf::SIZE; ++i) {
                    const Coord p = PackedLeaf::offsetToLocalCoord(i);
                    // Children 2p .. 2p + 1 (local to the 8^3 below) lie in child leaf 2p >> 2.
                    const int x = p[0] >> 1, y = p[1] >> 1, z = p[2] >> 1;
                    std::uint32_t merged = 0;
                    bool any = false;
                    if (const PackedLeaf* kid = kids[x][y][z]) {
                        for (int c = 0; c < 8; ++c) {
                            const Coord q((2 * p[0] + (c >> 2)) & 3,
                                          (2 * p[1] + ((c >> 1) & 1)) & 3,
                                          (2 * p[2] + (c & 1)) & 3);
                            const openvdb::Index at = PackedLeaf::coordToOffset(q);
                            if (!kid->isValueOn(at)) continue;
                            const std::uint32_t v = kid->getValue(at);
                            merged = any ? StatisticsHierarchy::merge(merged, v) : v;
                            any = true;
                        }
                    } else if (tileOn[x][y][z]) {
                        merged = tileValue[x][y][z];  // a tile counts at every voxel
                        any = true;
                    }
                    if (any) leaf.setValueOn(i, merged);
                }
            }
        });
    parent->setTransform(child.transform().copy());
    parent->transform().preScale(2.0);
    return parent;
}

using HierarchyLeaf = StatisticsHierarchy::PackedTree::LeafNodeType;

/// An input leaf's values as extremes per voxel, for reduceToRegions.
VoxelRange voxelRange(const FloatLeaf& leaf) {
    VoxelRange range;
    const float* values = leaf.buffer().data();
    for (openvdb::Index i = 0; i < FloatLeaf::SIZE; ++i) {
        const float value = values[i];
        const bool number = value == value;  // NaN is no one's minimum or maximum
        range.lo[i] = number ? value : std::numeric_limits<float>::infinity();
        range.hi[i] = number ? value : -std::numeric_limits<float>::infinity();
    }
    return range;
}

/// The hierarchy leaves an input leaf at @a origin merges into, b = 0 .. 7: along each axis
/// (bits 4, 2, 1 of b) its own at origin / 2 (bit clear) or the one 4 regions below (set),
/// which its first region along that axis is in.
Coord hierarchyLeafOf(const Coord& origin, int b) {
    return Coord(origin[0] / 2 - 4 * (b >> 2), origin[1] / 2 - 4 * ((b >> 1) & 1),
                 origin[2] / 2 - 4 * (b & 1));
}

/// Calls @a merge(b, at, r) for each of an input leaf's 5^3 regions r (its Partial's index):
/// the region is at offset @a at of the hierarchy leaf hierarchyLeafOf(origin, b).
template <typename Merge>
void forEachRegionOfLeaf(Merge&& merge) {
    for (int x = 0; x < kSpan; ++x)
        for (int y = 0; y < kSpan; ++y)
            for (int z = 0; z < kSpan; ++z) {
                // Region index 0 along an axis is local region 3 of the hierarchy leaf below;
                // 1 .. 4 are local 0 .. 3 of the leaf at origin / 2.
                const openvdb::Index at = HierarchyLeaf::coordToOffset(
                    Coord(x == 0 ? 3 : x - 1, y == 0 ? 3 : y - 1, z == 0 ? 3 : z - 1));
                merge(int(x == 0) << 2 | int(y == 0) << 1 | int(z == 0), at, regionIndex(x, y, z));
            }
}

/// Around one level-1 leaf's 64 regions, what lies outside the input leaves: whether a leaf
/// holds any of a region's corner voxels (touched), and the extremes of the corners that lie
/// in tiles or the background (+inf and -inf where none), which count with their constant
/// value, so that a surface between a leaf and a tile is not lost.
struct OutsideLeaves {
    bool touched[HierarchyLeaf::SIZE];
    float lo[HierarchyLeaf::SIZE], hi[HierarchyLeaf::SIZE];
};

void findOutsideLeaves(const HierarchyLeaf& leaf, const openvdb::FloatGrid::ConstAccessor& acc,
                       OutsideLeaves& out) {
    // The leaf's regions R0 .. R0+3 have corner voxels 2 R0 .. 2 R0 + 8: the input leaves at
    // 2 R0 + (0 or 8) per axis, looked up once here.
    const Coord v0(2 * leaf.origin()[0], 2 * leaf.origin()[1], 2 * leaf.origin()[2]);
    bool present[2][2][2];
    float tile[2][2][2];
    for (int bx = 0; bx < 2; ++bx)
        for (int by = 0; by < 2; ++by)
            for (int bz = 0; bz < 2; ++bz) {
                const Coord o = v0 + Coord(8 * bx, 8 * by, 8 * bz);
                present[bx][by][bz] = acc.probeConstLeaf(o) != nullptr;
                tile[bx][by][bz] = acc.getValue(o);  // a tile or background if no leaf
            }
    for (openvdb::Index i = 0; i < HierarchyLeaf::SIZE; ++i) {
        const Coord l = HierarchyLeaf::offsetToLocalCoord(i);
        float lo = std::numeric_limits<float>::infinity(), hi = -lo;
        bool touched = false;
        // Region R0 + l has voxels 2l .. 2l+2 (local): in the first input leaf, and in the
        // second too when 2l + 2 reaches 8 (l = 3).
        for (int bx = 0; bx <= (l[0] == 3); ++bx)
            for (int by = 0; by <= (l[1] == 3); ++by)
                for (int bz = 0; bz <= (l[2] == 3); ++bz) {
                    if (present[bx][by][bz]) {
                        touched = true;
                    } else {
                        lo = std::min(lo, tile[bx][by][bz]);
                        hi = std::max(hi, tile[bx][by][bz]);
                    }
                }
        out.touched[i] = touched;
        out.lo[i] = lo;
        out.hi[i] = hi;
    }
}

/// The quantizers' ranges: every value a region can hold, and the largest magnitudes.
struct Ranges {
    double vlo = std::numeric_limits<double>::infinity(), vhi = -vlo, gmax = 0.0, kmax = 0.0;

    void add(const Ranges& o) {
        vlo = std::min(vlo, o.vlo);
        vhi = std::max(vhi, o.vhi);
        gmax = std::max(gmax, o.gmax);
        kmax = std::max(kmax, o.kmax);
    }
};

/// @a r with every value outside the leaves: the background and every tile.
void addTiles(const openvdb::FloatGrid& grid, Ranges& r) {
    using FloatTree = openvdb::FloatGrid::TreeType;
    r.vlo = std::min<double>(r.vlo, grid.background());
    r.vhi = std::max<double>(r.vhi, grid.background());
    auto tiles = grid.tree().cbeginValueAll();
    tiles.setMaxDepth(FloatTree::ValueAllCIter::LEAF_DEPTH - 1);
    for (; tiles; ++tiles) {
        r.vlo = std::min<double>(r.vlo, *tiles);
        r.vhi = std::max<double>(r.vhi, *tiles);
    }
}

/// @a r with the values of @a leaf, active or not (a level set's inside reads -background):
/// every leaf voxel lies in a region. NaN is no one's minimum or maximum.
void addLeafValues(const FloatLeaf& leaf, Ranges& r) {
    float lo = std::numeric_limits<float>::infinity(), hi = -lo;
    const float* values = leaf.buffer().data();
    for (openvdb::Index i = 0; i < FloatLeaf::SIZE; ++i) {
        const float value = values[i];
        const bool number = value == value;
        lo = std::min(lo, number ? value : lo);
        hi = std::max(hi, number ? value : hi);
    }
    r.vlo = std::min<double>(r.vlo, lo);
    r.vhi = std::max<double>(r.vhi, hi);
}

/// A one-pass build's level-1 leaf's accumulator: its index, held in the leaf's value mask
/// while the input leaves merge into its values (the mask is written only with the level,
/// by addOutsideBytes), so the leaves find their accumulators by a probe, with no index
/// beside. Bit by bit: OpenVDB 10's NodeMask<2>::getWord, the mutable one, takes the word's
/// value for its address.
void setAccumulatorIndex(HierarchyLeaf& leaf, std::uint32_t index) {
    for (openvdb::Index b = 0; b < 32; ++b) leaf.getValueMask().set(b, (index >> b) & 1u);
}

std::uint32_t accumulatorIndex(const HierarchyLeaf& leaf) {
    return static_cast<std::uint32_t>(leaf.getValueMask().template getWord<openvdb::Index64>(0));
}

/// Level 1's leaves set to the merge's identity, and for a one-pass build (@a accumulate)
/// their accumulators, reset.
std::unique_ptr<MagnitudeAccumulator[]> startLevel1(
    openvdb::tree::LeafManager<StatisticsHierarchy::PackedTree>& out1, bool accumulate) {
    const std::uint32_t identity = StatisticsHierarchy::pack(255, 0, 0, 0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, out1.leafCount()), [&](const auto& range) {
        for (std::size_t i = range.begin(); i != range.end(); ++i)
            out1.leaf(i).fill(identity, false);
    });
    if (!accumulate) return nullptr;
    // Indices go in the order forEachLeafMagnitudes sweeps (sweepsBefore), so the leaves of a
    // run merge into accumulators side by side in memory rather than a tree node's stride
    // apart (the merges waited on memory).
    std::vector<std::uint32_t> sweepOrder(out1.leafCount());
    std::iota(sweepOrder.begin(), sweepOrder.end(), 0u);
    tbb::parallel_sort(sweepOrder.begin(), sweepOrder.end(), [&](std::uint32_t a, std::uint32_t b) {
        return sweepsBefore(out1.leaf(a).origin(), out1.leaf(b).origin());
    });
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, out1.leafCount()), [&](const auto& range) {
        for (std::size_t i = range.begin(); i != range.end(); ++i)
            setAccumulatorIndex(out1.leaf(sweepOrder[i]), static_cast<std::uint32_t>(i));
    });
    std::vector<std::uint32_t>().swap(sweepOrder);
    // On huge pages where the kernel gives them, and first touched by both threads: page
    // faults on 4 KiB pages, one thread at a time, were a third of the build's. From the heap
    // all the same, which the stages after the build reuse.
    std::unique_ptr<MagnitudeAccumulator[]> magnitudes(new MagnitudeAccumulator[out1.leafCount()]);
    adviseHugePages(magnitudes.get(), out1.leafCount() * sizeof(MagnitudeAccumulator));
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, out1.leafCount()), [&](const auto& range) {
        for (std::size_t i = range.begin(); i != range.end(); ++i) magnitudes[i].reset();
    });
    return magnitudes;
}

/// Every input leaf's regions merged into level 1's values, which start as the merge's
/// identity (startLevel1): the value bounds quantized by @a h (its value quantizer is set),
/// and the magnitudes either quantized too (the second of two passes: @a h's magnitude
/// quantizers are set) or, given @a magnitudes (one pass), kept exact there.
void mergeLeaves(const Volume& volume, const KernelSpec& kernel, const StatisticsHierarchy& h,
                 openvdb::tree::LeafManager<StatisticsHierarchy::PackedTree>& out1,
                 MagnitudeAccumulator* magnitudes) {
    using Level1Accessor = openvdb::tree::ValueAccessor<StatisticsHierarchy::PackedTree>;
    tbb::enumerable_thread_specific<Level1Accessor> level1Accessors(
        [&] { return Level1Accessor(out1.tree()); });
    forEachLeafMagnitudes(volume, kernel, [&](const FloatLeaf& leaf, const LeafMagnitudes& m) {
        // Per voxel first (a non-finite gradient or curvature counts as 0, below any other:
        // forEachLeafMagnitudes gives it so; a NaN value as neither extreme), then each
        // region's extremes, one axis at a time.
        Partial p;
        reduceToRegions(voxelRange(leaf), m, p);
        double bounds[4][kRegions];
        for (int r = 0; r < kRegions; ++r) {
            bounds[0][r] = p.lo[r];
            bounds[1][r] = p.hi[r];
            bounds[2][r] = p.grad[r];
            bounds[3][r] = p.curv[r];
        }
        std::uint8_t bytes[4][kRegions];
        h.valueQuantizer().down(bounds[0], bytes[0], kRegions);
        h.valueQuantizer().up(bounds[1], bytes[1], kRegions);
        if (magnitudes) {
            std::memset(bytes[2], 0, 2 * kRegions);  // merged at the end, from the accumulators
        } else {
            h.gradientQuantizer().up(bounds[2], bytes[2], kRegions);
            h.curvatureQuantizer().up(bounds[3], bytes[3], kRegions);
        }
        Level1Accessor& level1Leaves = level1Accessors.local();
        HierarchyLeaf* into[8];
        MagnitudeAccumulator* exact[8] = {};
        for (int b = 0; b < 8; ++b) {
            into[b] = level1Leaves.probeLeaf(hierarchyLeafOf(leaf.origin(), b));
            if (magnitudes) exact[b] = &magnitudes[accumulatorIndex(*into[b])];
        }
        // No two leaves that share a hierarchy leaf are visited at once: plain writes.
        forEachRegionOfLeaf([&](int b, openvdb::Index at, int r) {
            into[b]->setValueOnly(at, StatisticsHierarchy::merge(
                                          into[b]->getValue(at),
                                          StatisticsHierarchy::pack(bytes[0][r], bytes[1][r],
                                                                    bytes[2][r], bytes[3][r])));
            if (magnitudes) exact[b]->merge(at, p.grad[r], p.curv[r]);
        });
    });
}

/// The largest magnitudes at every leaf voxel: the first of two passes.
Ranges largestMagnitudes(const Volume& volume, const KernelSpec& kernel) {
    tbb::enumerable_thread_specific<Ranges> found;
    forEachLeafMagnitudes(volume, kernel, [&](const FloatLeaf&, const LeafMagnitudes& m) {
        Ranges& r = found.local();
        for (openvdb::Index i = 0; i < FloatLeaf::SIZE; ++i) {
            r.gmax = std::max<double>(r.gmax, m.gradient[i]);
            r.kmax = std::max<double>(r.kmax, m.meanCurvature[i]);
        }
    });
    Ranges ranges;
    for (const Ranges& r : found) ranges.add(r);  // extremes: the same in any order
    return ranges;
}

/// The largest magnitudes a one pass accumulated in @a magnitudes (@a count leaves).
Ranges largestMagnitudes(const MagnitudeAccumulator* magnitudes, std::size_t count) {
    return tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, count), Ranges(),
        [&](const tbb::blocked_range<std::size_t>& range, Ranges r) {
            for (std::size_t li = range.begin(); li != range.end(); ++li) {
                for (int i = 0; i < 64; ++i) {
                    r.gmax = std::max<double>(r.gmax, fromOrderKey(magnitudes[li].grad[i]));
                    r.kmax = std::max<double>(r.kmax, fromOrderKey(magnitudes[li].curv[i]));
                }
            }
            return r;
        },
        [](Ranges a, const Ranges& b) {
            a.add(b);
            return a;
        });
}

}  // namespace

std::size_t StatisticsHierarchy::buildBytes(std::size_t leaves, Passes passes) {
    // Per leaf: its accumulator (one pass) and the coarser levels, about a seventh of the
    // first (each level an eighth of the one below), leaf for leaf. The reserve covers the
    // threads' derivative blocks and the allocator's slack; measured on foot at 512^3
    // (docs/SCALE.md) with room to spare.
    constexpr std::size_t kReserve = std::size_t(48) << 20;
    const std::size_t perLeaf = (passes == Passes::Two ? 0 : sizeof(MagnitudeAccumulator)) +
                                sizeof(PackedTree::LeafNodeType) / 7 + 1;
    return leaves * perLeaf + kReserve;
}

StatisticsHierarchy::Passes StatisticsHierarchy::passesFor(std::size_t memoryLimit,
                                                           std::size_t held, std::size_t leaves) {
    if (memoryLimit == 0 || held + buildBytes(leaves, Passes::One) <= memoryLimit)
        return Passes::One;
    const std::size_t needed = buildBytes(leaves, Passes::Two);
    if (held + needed <= memoryLimit) return Passes::Two;
    throw memoryLimitError(memoryLimit, "the statistics hierarchy", held, "the hierarchy", needed);
}

namespace {

/// A one-pass build's level-1 leaf: its magnitudes, exact in @a a until now, quantized and
/// merged into its values.
void addMagnitudeBytes(const StatisticsHierarchy& h, const MagnitudeAccumulator& a,
                       HierarchyLeaf& leaf) {
    using PackedLeaf = HierarchyLeaf;
    double bounds[2][PackedLeaf::SIZE];  // gradient, curvature
    for (openvdb::Index i = 0; i < PackedLeaf::SIZE; ++i) {
        bounds[0][i] = fromOrderKey(a.grad[i]);
        bounds[1][i] = fromOrderKey(a.curv[i]);
    }
    std::uint8_t bytes[2][PackedLeaf::SIZE];
    h.gradientQuantizer().up(bounds[0], bytes[0], PackedLeaf::SIZE);
    h.curvatureQuantizer().up(bounds[1], bytes[1], PackedLeaf::SIZE);
    for (openvdb::Index i = 0; i < PackedLeaf::SIZE; ++i)
        leaf.setValueOnly(
            i, StatisticsHierarchy::merge(
                   leaf.getValue(i), StatisticsHierarchy::pack(255, 0, bytes[0][i], bytes[1][i])));
}

/// A level-1 leaf, merged as bytes: what lies outside the input leaves joins them, and only
/// the regions an input leaf touches are active (which overwrites a one-pass build's
/// accumulator index).
void addOutsideBytes(const StatisticsHierarchy& h, const OutsideLeaves& outside,
                     HierarchyLeaf& leaf) {
    using PackedLeaf = HierarchyLeaf;
    double tiles[2][PackedLeaf::SIZE];  // lo, hi
    for (openvdb::Index i = 0; i < PackedLeaf::SIZE; ++i) {
        tiles[0][i] = outside.lo[i];
        tiles[1][i] = outside.hi[i];
    }
    std::uint8_t bytes[2][PackedLeaf::SIZE];
    h.valueQuantizer().down(tiles[0], bytes[0], PackedLeaf::SIZE);
    h.valueQuantizer().up(tiles[1], bytes[1], PackedLeaf::SIZE);
    for (openvdb::Index i = 0; i < PackedLeaf::SIZE; ++i) {
        if (outside.touched[i])
            leaf.setValueOn(i, StatisticsHierarchy::merge(
                                   leaf.getValue(i),
                                   StatisticsHierarchy::pack(bytes[0][i], bytes[1][i], 0, 0)));
        else
            leaf.setValueOff(i, 0u);
    }
}

}  // namespace

StatisticsHierarchy StatisticsHierarchy::build(const Volume& volume, const KernelSpec& kernel,
                                               std::size_t memoryLimit, Passes passes) {
    const openvdb::FloatGrid& grid = *volume.grid;
    using FloatTree = openvdb::FloatGrid::TreeType;
    StatisticsHierarchy h;

    using PackedLeaf = PackedTree::LeafNodeType;
    static_assert(PackedLeaf::DIM == 4, "a hierarchy leaf spans 8 cells: one input leaf per axis");

    // The level-1 leaves: every region an input leaf touches (a leaf at origin o touches the
    // hierarchy leaves at o / 2 and, through its first region, the ones 4 regions below).
    openvdb::tree::LeafManager<const FloatTree> leaves(grid.tree());
    auto level1 = PackedGrid::create(0u);
    Ranges values;  // every value a region can hold
    {
        // Each thread touches the leaves of its input leaves in a tree of its own, then the
        // trees merge by moving their nodes: one thread allocating every leaf was a tenth of
        // the build on foot at 512^3. Every leaf holds 0 until merged into below, so the level
        // is the same for any thread count. Through an accessor: neighbouring input leaves
        // share the hierarchy's nodes. The same sweep reads the leaves' values, which with the
        // tiles' give the value quantizer before any derivative is taken.
        tbb::enumerable_thread_specific<PackedTree> parts([] { return PackedTree(0u); });
        tbb::enumerable_thread_specific<Ranges> found;
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.leafCount(), 256),
                          [&](const tbb::blocked_range<std::size_t>& range) {
                              openvdb::tree::ValueAccessor<PackedTree> acc(parts.local());
                              Ranges& r = found.local();
                              for (std::size_t i = range.begin(); i != range.end(); ++i) {
                                  const Coord base = firstRegion(leaves.leaf(i).origin());
                                  for (int x = 0; x < kSpan; x += 2)
                                      for (int y = 0; y < kSpan; y += 2)
                                          for (int z = 0; z < kSpan; z += 2)
                                              acc.touchLeaf(base + Coord(x, y, z));
                                  addLeafValues(leaves.leaf(i), r);
                              }
                          });
        for (PackedTree& part : parts) level1->tree().merge(part, openvdb::MERGE_NODES);
        for (const Ranges& r : found) values.add(r);  // extremes: the same in any order
    }
    openvdb::tree::LeafManager<PackedTree> out1(level1->tree());
    // The memory limit picks the passes, once the layout says how many leaves there are.
    if (passes == Passes::ByLimit) {
        passes = passesFor(memoryLimit, memoryLimit > 0 ? heldBytes() : 0, out1.leafCount());
    } else {
        checkRoomFor(memoryLimit, "the statistics hierarchy", "the hierarchy",
                     buildBytes(out1.leafCount(), passes));
    }
    h.mPasses = passes;

    // Every value a region can hold also counts outside the leaves.
    addTiles(grid, values);
    h.mValue = Quantizer(values.vlo, values.vhi);
    const auto setMagnitudeQuantizers = [&h](const Ranges& largest) {
        h.mGradient = Quantizer(0.0, largest.gmax);
        h.mCurvature = Quantizer(0.0, largest.kmax);
    };
    std::unique_ptr<MagnitudeAccumulator[]> magnitudes = startLevel1(out1, passes == Passes::One);
    if (passes == Passes::Two) setMagnitudeQuantizers(largestMagnitudes(volume, kernel));
    mergeLeaves(volume, kernel, h, out1, magnitudes.get());
    if (passes == Passes::One)
        setMagnitudeQuantizers(largestMagnitudes(magnitudes.get(), out1.leafCount()));

    // Level 1: every region touched by an input leaf, as merged above; voxels outside leaves
    // (tiles, background) count with their constant value.
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, out1.leafCount()),
                      [&](const tbb::blocked_range<std::size_t>& range) {
                          auto acc = grid.getConstAccessor();
                          OutsideLeaves outside;
                          for (std::size_t li = range.begin(); li != range.end(); ++li) {
                              PackedLeaf& leaf = out1.leaf(li);
                              findOutsideLeaves(leaf, acc, outside);
                              if (magnitudes)
                                  addMagnitudeBytes(h, magnitudes[accumulatorIndex(leaf)], leaf);
                              addOutsideBytes(h, outside, leaf);
                          }
                      });
    magnitudes.reset();
    level1->tree().prune();
    level1->setTransform(grid.transform().copy());
    level1->transform().preScale(2.0);
    h.mLevels.push_back(level1);

    // Coarser levels: a region's children are the 2x2x2 regions below it. Regions on both
    // sides of the origin meet only at -1 and 0, so stop when a level no longer shrinks.
    while (h.mLevels.back()->activeVoxelCount() > 1) {
        auto parent = coarserLevel(*h.mLevels.back());
        const bool shrank = parent->activeVoxelCount() < h.mLevels.back()->activeVoxelCount();
        h.mLevels.push_back(parent);
        if (!shrank) break;
    }
    return h;
}

}  // namespace vdbhatch
