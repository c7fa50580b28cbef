#include <openvdb/tree/LeafManager.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>
#include <vdbhatch/util/Clones.h>
#include <vdbhatch/util/ValueRange.h>

#include <cstdint>
#include <limits>
#include <utility>

namespace vdbhatch {

namespace {

/// Folds the active values of one leaf's @a values (by @a words of its value mask) into lo and
/// hi: words wholly on or off in loops the compiler vectorizes, the others bit by bit. NaN is
/// no one's extreme (v < lo fails).
VDBHATCH_HOT_CLONES
void foldActiveRange(const float* values, const std::uint64_t* words, float& lo, float& hi) {
    float l = lo, h = hi;
    for (int w = 0; w < 8; ++w, values += 64) {
        std::uint64_t bits = words[w];
        if (bits == ~std::uint64_t(0)) {
            for (int i = 0; i < 64; ++i) {
                l = values[i] < l ? values[i] : l;
                h = h < values[i] ? values[i] : h;
            }
            continue;
        }
        for (; bits; bits &= bits - 1) {
            const float v = values[__builtin_ctzll(bits)];
            l = v < l ? v : l;
            h = h < v ? v : h;
        }
    }
    lo = l;
    hi = h;
}

}  // namespace

openvdb::math::MinMax<float> activeValueRange(const openvdb::FloatTree& tree) {
    using Range = openvdb::math::MinMax<float>;
    using Leaf = openvdb::FloatTree::LeafNodeType;
    static_assert(Leaf::NodeMaskType::WORD_COUNT == 8, "a leaf's mask is 8 words");
    constexpr float kInf = std::numeric_limits<float>::infinity();
    openvdb::tree::LeafManager<const openvdb::FloatTree> leaves(tree);
    // tools::minMax visits the active values one by one through an iterator: a twentieth of
    // `vdb_hatch stats` on foot at 512^3.
    auto [lo, hi] = tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, leaves.leafCount()),
        std::pair<float, float>(kInf, -kInf),
        [&](const tbb::blocked_range<std::size_t>& r, std::pair<float, float> m) {
            for (std::size_t li = r.begin(); li != r.end(); ++li) {
                const Leaf& leaf = leaves.leaf(li);
                std::uint64_t words[8];
                for (openvdb::Index w = 0; w < 8; ++w)
                    words[w] = leaf.getValueMask().getWord<std::uint64_t>(w);
                foldActiveRange(leaf.buffer().data(), words, m.first, m.second);
            }
            return m;
        },
        [](std::pair<float, float> a, std::pair<float, float> b) {
            return std::pair<float, float>(b.first < a.first ? b.first : a.first,
                                           a.second < b.second ? b.second : a.second);
        });
    auto tiles = tree.cbeginValueOn();
    tiles.setMaxDepth(openvdb::FloatTree::ValueOnCIter::LEAF_DEPTH - 1);
    for (; tiles; ++tiles) {
        const float v = *tiles;
        lo = v < lo ? v : lo;
        hi = hi < v ? v : hi;
    }
    return lo <= hi ? Range(lo, hi) : Range();
}

openvdb::math::MinMax<float> gridValueRange(const openvdb::FloatGrid& grid) {
    openvdb::math::MinMax<float> range(grid.background(), grid.background());
    if (grid.activeVoxelCount() > 0) {
        const auto active = activeValueRange(grid.tree());
        if (active.min() <= active.max()) {
            range.add(active.min());
            range.add(active.max());
        }
    }
    return range;
}

openvdb::math::MinMax<float> valueRange(const Volume& volume) {
    return volume.knownRange ? *volume.knownRange : gridValueRange(*volume.grid);
}

}  // namespace vdbhatch
