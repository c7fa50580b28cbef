#include "BrickAtlas.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <limits>

namespace vdbhatch::view {

namespace {

using Leaf = openvdb::FloatGrid::TreeType::LeafNodeType;
static_assert(Leaf::DIM == kAtlasBlock, "a block is one leaf");

/// What fills each block from the table's first block to one past its last on every axis (the
/// aprons read one voxel into the next block): its leaf, or else the value of the tile or
/// background that covers it.
class BlockSources {
public:
    BlockSources(const openvdb::FloatGrid& grid, const openvdb::Coord& first,
                 const openvdb::Coord& size)
        : mSize(size + openvdb::Coord(1)),
          mLeaves(std::size_t(mSize.x()) * mSize.y() * mSize.z()),
          mValues(mLeaves.size()) {
        tbb::parallel_for(0, mSize.z(), [&](int k) {
            auto acc = grid.getConstAccessor();
            for (int j = 0; j < mSize.y(); ++j)
                for (int i = 0; i < mSize.x(); ++i) {
                    const openvdb::Coord origin((first.x() + i) * kAtlasBlock,
                                                (first.y() + j) * kAtlasBlock,
                                                (first.z() + k) * kAtlasBlock);
                    const std::size_t at = index(i, j, k);
                    mLeaves[at] = acc.probeConstLeaf(origin);
                    mValues[at] = mLeaves[at] ? 0.0f : acc.getValue(origin);
                }
        });
    }

    const Leaf* leaf(int i, int j, int k) const { return mLeaves[index(i, j, k)]; }
    float value(int i, int j, int k) const { return mValues[index(i, j, k)]; }

    /// True when the 9^3 samples of block (i, j, k) come from constants alone, all equal.
    bool uniform(int i, int j, int k) const {
        const float v = value(i, j, k);
        for (int d = 0; d < 8; ++d) {
            const int x = i + (d & 1), y = j + ((d >> 1) & 1), z = k + (d >> 2);
            if (leaf(x, y, z) || value(x, y, z) != v) return false;
        }
        return true;
    }

    /// Writes the quantized 9^3 samples of block (i, j, k) to @a out, x fastest, with
    /// @a rowStride between rows (y) and @a sliceStride between slices (z); returns their
    /// smallest and largest.
    std::pair<std::uint16_t, std::uint16_t> gather(int i, int j, int k, double lo, double scale,
                                                   std::uint16_t* out, std::size_t rowStride,
                                                   std::size_t sliceStride) const {
        std::uint16_t smallest = 65535, largest = 0;
        for (int d = 0; d < 8; ++d) {
            const int dx = d & 1, dy = (d >> 1) & 1, dz = d >> 2;
            const Leaf* source = leaf(i + dx, j + dy, k + dz);
            const std::uint16_t constant =
                source ? 0 : quantizeSample(value(i + dx, j + dy, k + dz), lo, scale);
            // The part of the 9^3 footprint that lies in this neighbour: its whole 8^3 for
            // d = 0, else the one-voxel layer past the block's upper face, edge or corner.
            const int x0 = dx * kAtlasBlock, x1 = dx ? kAtlasSlot : kAtlasBlock;
            const int y0 = dy * kAtlasBlock, y1 = dy ? kAtlasSlot : kAtlasBlock;
            const int z0 = dz * kAtlasBlock, z1 = dz ? kAtlasSlot : kAtlasBlock;
            for (int z = z0; z < z1; ++z)
                for (int y = y0; y < y1; ++y) {
                    std::uint16_t* row = out + std::size_t(z) * sliceStride + y * rowStride;
                    for (int x = x0; x < x1; ++x) {
                        std::uint16_t q = constant;
                        if (source) {
                            // A leaf stores x slowest: offset (x << 6) | (y << 3) | z.
                            const openvdb::Index offset =
                                openvdb::Index(((x - x0) << 6) | ((y - y0) << 3) | (z - z0));
                            q = quantizeSample(source->getValue(offset), lo, scale);
                        }
                        row[x] = q;
                        smallest = std::min(smallest, q);
                        largest = std::max(largest, q);
                    }
                }
        }
        return {smallest, largest};
    }

private:
    std::size_t index(int i, int j, int k) const {
        return (std::size_t(k) * mSize.y() + j) * mSize.x() + i;
    }

    openvdb::Coord mSize;
    std::vector<const Leaf*> mLeaves;
    std::vector<float> mValues;
};

/// Slots per axis for @a count blocks, about a cube, within @a perAxis; none when it cannot.
std::optional<openvdb::Coord> slotLayout(std::size_t count, int perAxis) {
    const int side = std::max(1, int(std::ceil(std::cbrt(double(count)) - 1e-9)));
    const int sx = std::min(side, perAxis), sy = sx;
    const std::size_t sz =
        std::max<std::size_t>(1, (count + std::size_t(sx) * sy - 1) / (std::size_t(sx) * sy));
    if (sz > std::size_t(perAxis)) return std::nullopt;
    return openvdb::Coord(sx, sy, int(sz));
}

}  // namespace

std::optional<BrickAtlas> buildBrickAtlas(const openvdb::FloatGrid& grid,
                                          const openvdb::CoordBBox& box, double lo, double scale,
                                          const AtlasLimits& limits) {
    BrickAtlas atlas;
    // Block origins and aprons reach a block past the box each way: a box at the very edge of
    // the 32-bit index space stays with the dense brick.
    for (int a = 0; a < 3; ++a) {
        if (std::int64_t(box.min()[a]) - 2 * kAtlasBlock < std::numeric_limits<int>::min() ||
            std::int64_t(box.max()[a]) + 2 * kAtlasBlock > std::numeric_limits<int>::max()) {
            return std::nullopt;
        }
    }
    // Rays march from half a voxel before the box's first voxel centres, so the table starts
    // at the block that holds that half voxel: one layer more where the box starts on a
    // block's first voxel. Its samples, clamped to the box, lie on its upper apron.
    // (An arithmetic shift rounds down for negative voxels too.)
    atlas.firstBlock = box.min().offsetBy(-1) >> 3;
    const openvdb::Coord lastBlock = box.max() >> 3;
    atlas.tableSize = lastBlock - atlas.firstBlock + openvdb::Coord(1);
    const openvdb::Coord& n = atlas.tableSize;
    const double blocks = double(n.x()) * n.y() * n.z();
    if (blocks > double(limits.maxBlocks) || n.x() > limits.maxSize || n.y() > limits.maxSize ||
        n.z() > limits.maxSize) {
        return std::nullopt;
    }
    const BlockSources sources(grid, atlas.firstBlock, n);
    const std::size_t count = std::size_t(n.x()) * n.y() * n.z();
    atlas.table.assign(count * 4, 0);
    atlas.ranges.assign(count * 2, 0);
    std::vector<std::uint8_t> stored(count, 0);
    auto blockIndex = [&](int i, int j, int k) { return (std::size_t(k) * n.y() + j) * n.x() + i; };

    // Which blocks vary, and every block's range; a varying block's samples are gathered
    // here once to find out and once more below into its slot.
    tbb::parallel_for(0, n.z(), [&](int k) {
        std::uint16_t scratch[kAtlasSlot * kAtlasSlot * kAtlasSlot];
        for (int j = 0; j < n.y(); ++j)
            for (int i = 0; i < n.x(); ++i) {
                const std::size_t b = blockIndex(i, j, k);
                std::pair<std::uint16_t, std::uint16_t> range;
                if (sources.uniform(i, j, k)) {
                    const std::uint16_t q = quantizeSample(sources.value(i, j, k), lo, scale);
                    range = {q, q};
                } else {
                    range = sources.gather(i, j, k, lo, scale, scratch, kAtlasSlot,
                                           kAtlasSlot * kAtlasSlot);
                }
                atlas.ranges[2 * b] = range.first;
                atlas.ranges[2 * b + 1] = range.second;
                stored[b] = range.first != range.second;
                if (!stored[b]) atlas.table[4 * b] = range.first;
            }
    });

    std::size_t used = 0;
    for (std::uint8_t s : stored) used += s;
    const int perAxis = limits.maxSize / kAtlasSlot;
    const std::optional<openvdb::Coord> slots = slotLayout(used, perAxis);
    if (!slots) return std::nullopt;
    atlas.slots = *slots;
    atlas.usedSlots = used;
    const openvdb::Coord size = atlas.atlasSize();
    const std::size_t texels = std::size_t(size.x()) * size.y() * size.z();
    const std::size_t slotCount = std::size_t(atlas.slots.x()) * atlas.slots.y() * atlas.slots.z();
    if ((texels + 4 * count + 4 * slotCount) * sizeof(std::uint16_t) + count > limits.maxBytes) {
        return std::nullopt;
    }

    // Slots in table order, so the same grid packs the same way; each slot names its block.
    atlas.slotBlocks.assign(4 * slotCount, 0);
    std::uint32_t next = 0;
    for (std::size_t b = 0; b < count; ++b) {
        if (!stored[b]) continue;
        const std::uint32_t sx = next % std::uint32_t(atlas.slots.x());
        const std::uint32_t sy =
            (next / std::uint32_t(atlas.slots.x())) % std::uint32_t(atlas.slots.y());
        const std::uint32_t sz = next / std::uint32_t(atlas.slots.x() * atlas.slots.y());
        atlas.table[4 * b] = std::uint16_t(sx);
        atlas.table[4 * b + 1] = std::uint16_t(sy);
        atlas.table[4 * b + 2] = std::uint16_t(sz);
        atlas.table[4 * b + 3] = 1;
        std::uint16_t* block = &atlas.slotBlocks[4 * std::size_t(next)];
        block[0] = std::uint16_t(b % std::size_t(n.x()));
        block[1] = std::uint16_t(b / std::size_t(n.x()) % std::size_t(n.y()));
        block[2] = std::uint16_t(b / (std::size_t(n.x()) * n.y()));
        block[3] = 1;
        ++next;
    }

    atlas.texels.assign(texels, 0);
    const std::size_t row = std::size_t(size.x()), slice = row * std::size_t(size.y());
    tbb::parallel_for(0, n.z(), [&](int k) {
        for (int j = 0; j < n.y(); ++j)
            for (int i = 0; i < n.x(); ++i) {
                const std::size_t b = blockIndex(i, j, k);
                if (!stored[b]) continue;
                const std::size_t corner = std::size_t(atlas.table[4 * b]) * kAtlasSlot +
                                           std::size_t(atlas.table[4 * b + 1]) * kAtlasSlot * row +
                                           std::size_t(atlas.table[4 * b + 2]) * kAtlasSlot * slice;
                sources.gather(i, j, k, lo, scale, atlas.texels.data() + corner, row, slice);
            }
    });
    return atlas;
}

}  // namespace vdbhatch::view
