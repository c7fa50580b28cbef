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
        Partial& p = partials[leafIndex.at(leaf.origin())];
        p.lo.fill(std::numeric_limits<float>::infinity());
        p.hi.fill(-std::numeric_limits<float>::infinity());
        p.grad.fill(0.0f);
        p.curv.fill(0.0f);
        for (openvdb::Index i = 0; i < FloatLeaf::SIZE; ++i) {
            const float value = leaf.getValue(i);
            const float g = static_cast<float>(d[i].gradient.length());
            const CurvatureValues c = principalCurvatureValues(d[i], volume.polarity, options);
            const float k = static_cast<float>(std::abs(c.meanCurvature()));
            const Coord v = FloatLeaf::offsetToLocalCoord(i);
            // Voxel v (local) lies in region floor(v/2) and, when v is even, also the one below.
            int from[3], to[3];
            for (int a = 0; a < 3; ++a) {
                to[a] = v[a] / 2 + 1;
                from[a] = v[a] % 2 == 0 ? to[a] - 1 : to[a];
            }
            for (int x = from[0]; x <= to[0]; ++x)
                for (int y = from[1]; y <= to[1]; ++y)
                    for (int z = from[2]; z <= to[2]; ++z) {
                        const int r = regionIndex(x, y, z);
                        p.lo[r] = std::min(p.lo[r], value);
                        p.hi[r] = std::max(p.hi[r], value);
                        if (std::isfinite(g)) p.grad[r] = std::max(p.grad[r], g);
                        if (std::isfinite(k)) p.curv[r] = std::max(p.curv[r], k);
                    }
        }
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
