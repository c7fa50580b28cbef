#include <openvdb/tree/LeafManager.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/Volume.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <vector>

namespace vdbhatch {

const char* polarityName(Polarity p) { return p == Polarity::LevelSet ? "levelset" : "density"; }

Polarity parsePolarity(const std::string& name) {
    if (name == "levelset") return Polarity::LevelSet;
    if (name == "density") return Polarity::Density;
    throw usageError("unknown polarity '" + name + "' (use levelset or density)");
}

namespace {

/// One step of the hash: splitmix64's finalizer over the running value and the next word.
std::uint64_t mix(std::uint64_t h, std::uint64_t word) {
    std::uint64_t z = h + 0x9e3779b97f4a7c15ull + word;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

std::uint64_t bitsOf(float v) {
    std::uint32_t b;
    std::memcpy(&b, &v, sizeof b);
    return b;
}

std::uint64_t coordWord(const openvdb::Coord& c, int level) {
    return (std::uint64_t(std::uint32_t(c[0])) << 32) ^ (std::uint64_t(std::uint32_t(c[1])) << 11) ^
           std::uint64_t(std::uint32_t(c[2])) ^ (std::uint64_t(level) << 61);
}

}  // namespace

std::string volumeFingerprint(const openvdb::FloatGrid& grid) {
    // Leaves hashed in parallel, each on its own, then joined in the tree's order.
    openvdb::tree::LeafManager<const openvdb::FloatTree> leaves(grid.tree());
    std::vector<std::uint64_t> hashes(leaves.leafCount());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.leafCount()),
                      [&](const tbb::blocked_range<std::size_t>& range) {
                          for (std::size_t i = range.begin(); i != range.end(); ++i) {
                              const auto& leaf = leaves.leaf(i);
                              std::uint64_t h = mix(0, coordWord(leaf.origin(), 0));
                              for (openvdb::Index w = 0; w < 8; ++w)
                                  h = mix(h, leaf.getValueMask().getWord<std::uint64_t>(w));
                              const float* v = leaf.buffer().data();
                              for (openvdb::Index n = 0; n < leaf.SIZE; n += 2)
                                  h = mix(h, bitsOf(v[n]) << 32 | bitsOf(v[n + 1]));
                              hashes[i] = h;
                          }
                      });
    std::uint64_t h = mix(0, bitsOf(grid.background()));
    for (const std::uint64_t leaf : hashes) h = mix(h, leaf);
    // Tiles only: the leaves' values are in their hashes.
    auto it = grid.tree().cbeginValueAll();
    it.setMaxDepth(openvdb::FloatTree::RootNodeType::LEVEL - 1);
    for (; it; ++it) {
        h = mix(h, coordWord(it.getCoord(), int(it.getLevel())));
        h = mix(h, bitsOf(*it) << 1 | (it.isValueOn() ? 1u : 0u));
    }
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
    return hex;
}

}  // namespace vdbhatch
