#include <openvdb/tree/LeafManager.h>
#include <tbb/parallel_for.h>
#include <vdbhatch/geometry/BulkCurvature.h>
#include <vdbhatch/geometry/Curvature.h>
#include <vdbhatch/geometry/Derivatives.h>
#include <vdbhatch/hierarchy/StatisticsHierarchy.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <unordered_map>

namespace vdbhatch {

using openvdb::Coord;

Quantizer::Quantizer(double lo_, double hi_) : lo(lo_) {
    const double span = hi_ - lo_;
    step = span > 0.0 && std::isfinite(span) ? span / 255.0 : 1.0;
}

std::uint8_t Quantizer::down(double v) const {
    const double q = std::floor((v - lo) / step);
    std::uint8_t r = static_cast<std::uint8_t>(std::clamp(q, 0.0, 255.0));
    while (r > 0 && decode(r) > v) --r;  // guard against rounding in (v - lo) / step
    return r;
}

std::uint8_t Quantizer::up(double v) const {
    const double q = std::ceil((v - lo) / step);
    std::uint8_t r = static_cast<std::uint8_t>(std::clamp(q, 0.0, 255.0));
    while (r < 255 && decode(r) < v) ++r;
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

bool StatisticsHierarchy::region(int l, const Coord& r, RegionStats& out) const {
    std::uint32_t v = 0;
    if (l < 1 || l > levelCount() || !level(l).tree().probeValue(r, v)) return false;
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

/// One input leaf's contribution to the level-1 regions it touches.
struct Partial {
    std::array<float, kRegions> lo, hi, grad, curv;
};

struct CoordHash {
    std::size_t operator()(const Coord& c) const { return c.hash<24>(); }
};

int regionIndex(int x, int y, int z) { return (x * kSpan + y) * kSpan + z; }

/// The first level-1 region an input leaf at @a origin touches (origin / 2 - 1 per axis).
Coord firstRegion(const Coord& origin) {
    return Coord(origin[0] / 2 - 1, origin[1] / 2 - 1, origin[2] / 2 - 1);
}

/// Voxel v (local, per axis) lies in region v / 2 + 1 of the 5 a leaf touches and, when v is
/// even, in region v / 2 too: region r holds voxels 2r - 2 .. 2r, clipped to the leaf.
constexpr int kFirstVoxel[kSpan] = {0, 0, 2, 4, 6};
constexpr int kLastVoxel[kSpan] = {0, 2, 4, 6, 7};

/// One leaf's statistics per voxel (by linear offset, x * 64 + y * 8 + z), before reduction.
struct VoxelStats {
    std::array<float, 512> lo, hi, grad, curv;
};

/// Reduces @a in (sizes nx x ny x nz, z fastest) along z into @a out (nx x ny x 5): each
/// region's minimum (lo) or maximum of its voxels. Called once per axis, the axes rotating,
/// it turns the leaf's 8^3 voxels into its 5^3 regions with 3 x 5 comparisons per row
/// instead of one update per region a voxel is in (up to 8).
template <typename Op>
void reduceAxis(const float* in, int rows, float* out, Op op) {
    for (int row = 0; row < rows; ++row, in += 8, out += kSpan)
        for (int r = 0; r < kSpan; ++r) {
            float v = in[kFirstVoxel[r]];
            for (int i = kFirstVoxel[r] + 1; i <= kLastVoxel[r]; ++i) v = op(v, in[i]);
            out[r] = v;
        }
}

/// Moves the fastest axis of @a in (a x b x c, c fastest) to the slowest: out is c x a x b.
void rotateAxes(const float* in, int a, int b, int c, float* out) {
    for (int i = 0; i < a; ++i)
        for (int j = 0; j < b; ++j)
            for (int k = 0; k < c; ++k) out[(k * a + i) * b + j] = in[(i * b + j) * c + k];
}

/// One statistic of the leaf's 8^3 voxels reduced to its 5^3 regions, in regionIndex order.
template <typename Op>
void reduceStatistic(const std::array<float, 512>& voxels, std::array<float, kRegions>& out,
                     Op op) {
    float a[8 * 8 * kSpan], b[8 * 8 * kSpan], c[8 * kSpan * kSpan], d[8 * kSpan * kSpan];
    reduceAxis(voxels.data(), 64, a, op);  // x y rz
    rotateAxes(a, 8, 8, kSpan, b);         // rz x y
    reduceAxis(b, kSpan * 8, c, op);       // rz x ry
    rotateAxes(c, kSpan, 8, kSpan, d);     // ry rz x
    float e[kRegions], f[kRegions];
    reduceAxis(d, kSpan * kSpan, e, op);    // ry rz rx
    rotateAxes(e, kSpan, kSpan, kSpan, f);  // rx ry rz
    std::copy(f, f + kRegions, out.begin());
}

void reduceToRegions(const VoxelStats& voxels, Partial& out) {
    const auto smaller = [](float x, float y) { return std::min(x, y); };
    const auto larger = [](float x, float y) { return std::max(x, y); };
    reduceStatistic(voxels.lo, out.lo, smaller);
    reduceStatistic(voxels.hi, out.hi, larger);
    reduceStatistic(voxels.grad, out.grad, larger);
    reduceStatistic(voxels.curv, out.curv, larger);
}

}  // namespace

StatisticsHierarchy StatisticsHierarchy::build(const Volume& volume, const KernelSpec& kernel) {
    const openvdb::FloatGrid& grid = *volume.grid;
    using FloatTree = openvdb::FloatGrid::TreeType;
    StatisticsHierarchy h;

    // Pass 1, TBB over input leaves: value range, largest |gradient| and |mean curvature| of
    // every level-1 region each leaf touches.
    openvdb::tree::LeafManager<const FloatTree> leaves(grid.tree());
    std::unordered_map<Coord, std::size_t, CoordHash> leafIndex;
    leafIndex.reserve(leaves.leafCount());
    for (std::size_t i = 0; i < leaves.leafCount(); ++i) leafIndex[leaves.leaf(i).origin()] = i;
    std::vector<Partial> partials(leaves.leafCount());
    const CurvatureOptions options = CurvatureOptions::forVolume(volume);
    forEachLeafDerivatives(grid, kernel, [&](const FloatLeaf& leaf, const Derivatives* d) {
        // Per voxel first (a non-finite gradient or curvature counts as 0, below any other;
        // a NaN value as neither extreme), then each region's extremes, one axis at a time.
        VoxelStats voxels;
        for (openvdb::Index i = 0; i < FloatLeaf::SIZE; ++i) {
            const float g = static_cast<float>(d[i].gradient.length());
            const CurvatureValues c = principalCurvatureValues(d[i], volume.polarity, options);
            const float k = static_cast<float>(std::abs(c.meanCurvature()));
            const float value = leaf.getValue(i);
            const bool number = !std::isnan(value);  // NaN is no one's minimum or maximum
            voxels.lo[i] = number ? value : std::numeric_limits<float>::infinity();
            voxels.hi[i] = number ? value : -std::numeric_limits<float>::infinity();
            voxels.grad[i] = std::isfinite(g) ? g : 0.0f;
            voxels.curv[i] = std::isfinite(k) ? k : 0.0f;
        }
        reduceToRegions(voxels, partials[leafIndex.at(leaf.origin())]);
    });
    // Ranges for the quantizers: every value a region can hold, that is every leaf voxel
    // (active or not: a level set's inside reads -background), every tile, the background.
    double vlo = grid.background(), vhi = grid.background(), gmax = 0.0, kmax = 0.0;
    for (const Partial& p : partials) {
        vlo = std::min<double>(vlo, *std::min_element(p.lo.begin(), p.lo.end()));
        vhi = std::max<double>(vhi, *std::max_element(p.hi.begin(), p.hi.end()));
        gmax = std::max<double>(gmax, *std::max_element(p.grad.begin(), p.grad.end()));
        kmax = std::max<double>(kmax, *std::max_element(p.curv.begin(), p.curv.end()));
    }
    auto tiles = grid.tree().cbeginValueAll();
    tiles.setMaxDepth(FloatTree::ValueAllCIter::LEAF_DEPTH - 1);
    for (; tiles; ++tiles) {
        vlo = std::min<double>(vlo, *tiles);
        vhi = std::max<double>(vhi, *tiles);
    }
    h.mValue = Quantizer(vlo, vhi);
    h.mGradient = Quantizer(0.0, gmax);
    h.mCurvature = Quantizer(0.0, kmax);

    // Level 1: every region touched by an input leaf, combined from the (at most 2 per axis)
    // leaves that hold its voxels; voxels outside leaves (tiles, background) count with their
    // constant value, so a surface between a leaf and a tile is not lost.
    auto level1 = PackedGrid::create(0u);
    for (std::size_t i = 0; i < leaves.leafCount(); ++i) {
        const Coord base = firstRegion(leaves.leaf(i).origin());
        for (int x = 0; x < kSpan; x += 2)
            for (int y = 0; y < kSpan; y += 2)
                for (int z = 0; z < kSpan; z += 2) level1->tree().touchLeaf(base + Coord(x, y, z));
    }
    openvdb::tree::LeafManager<PackedTree> out1(level1->tree());
    using PackedLeaf = PackedTree::LeafNodeType;
    static_assert(PackedLeaf::DIM == 4, "a hierarchy leaf spans 8 cells: one input leaf per axis");
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, out1.leafCount()),
        [&](const tbb::blocked_range<std::size_t>& range) {
            auto acc = grid.getConstAccessor();
            for (std::size_t li = range.begin(); li != range.end(); ++li) {
                auto& leaf = out1.leaf(li);
                // The leaf's regions R0 .. R0+3 have corner voxels 2 R0 .. 2 R0 + 8: the input
                // leaves at 2 R0 + (0 or 8) per axis, looked up once here.
                const Coord v0(2 * leaf.origin()[0], 2 * leaf.origin()[1], 2 * leaf.origin()[2]);
                const Partial* part[2][2][2];
                float tile[2][2][2];
                for (int bx = 0; bx < 2; ++bx)
                    for (int by = 0; by < 2; ++by)
                        for (int bz = 0; bz < 2; ++bz) {
                            const Coord o = v0 + Coord(8 * bx, 8 * by, 8 * bz);
                            const auto it = leafIndex.find(o);
                            part[bx][by][bz] =
                                it == leafIndex.end() ? nullptr : &partials[it->second];
                            tile[bx][by][bz] = acc.getValue(o);  // a tile or background if no leaf
                        }
                for (openvdb::Index i = 0; i < PackedLeaf::SIZE; ++i) {
                    const Coord l = PackedLeaf::offsetToLocalCoord(i);
                    float lo = std::numeric_limits<float>::infinity(), hi = -lo, g = 0.f, k = 0.f;
                    bool touched = false;
                    // Region R0 + l has voxels 2l .. 2l+2 (local): in the first input leaf, and in
                    // the second too when 2l + 2 reaches 8 (l = 3).
                    for (int bx = 0; bx <= (l[0] == 3); ++bx)
                        for (int by = 0; by <= (l[1] == 3); ++by)
                            for (int bz = 0; bz <= (l[2] == 3); ++bz) {
                                const Partial* p = part[bx][by][bz];
                                if (!p) {
                                    lo = std::min(lo, tile[bx][by][bz]);
                                    hi = std::max(hi, tile[bx][by][bz]);
                                    continue;
                                }
                                touched = true;
                                // Index among the 5 regions the input leaf touches (from its
                                // origin / 2 - 1): l + 1 in the first leaf, 0 in the second.
                                const int ri = regionIndex(bx ? 0 : l[0] + 1, by ? 0 : l[1] + 1,
                                                           bz ? 0 : l[2] + 1);
                                lo = std::min(lo, p->lo[ri]);
                                hi = std::max(hi, p->hi[ri]);
                                g = std::max(g, p->grad[ri]);
                                k = std::max(k, p->curv[ri]);
                            }
                    if (!touched) continue;
                    leaf.setValueOn(i, pack(h.mValue.down(lo), h.mValue.up(hi), h.mGradient.up(g),
                                            h.mCurvature.up(k)));
                }
            }
        });
    level1->tree().prune();
    level1->setTransform(grid.transform().copy());
    level1->transform().preScale(2.0);
    h.mLevels.push_back(level1);

    // Coarser levels: a region's children are the 2x2x2 regions below it. Regions on both
    // sides of the origin meet only at -1 and 0, so stop when a level no longer shrinks.
    while (h.mLevels.back()->activeVoxelCount() > 1) {
        const PackedGrid& child = *h.mLevels.back();
        auto parent = PackedGrid::create(0u);
        auto acc = parent->getAccessor();
        for (auto it = child.cbeginValueOn(); it; ++it) {
            const Coord p(it.getCoord()[0] >> 1, it.getCoord()[1] >> 1, it.getCoord()[2] >> 1);
            std::uint32_t cur;
            acc.setValueOn(p, acc.probeValue(p, cur) ? merge(cur, *it) : *it);
        }
        parent->setTransform(child.transform().copy());
        parent->transform().preScale(2.0);
        const bool shrank = parent->activeVoxelCount() < child.activeVoxelCount();
        h.mLevels.push_back(parent);
        if (!shrank) break;
    }
    return h;
}

}  // namespace vdbhatch
