/// @file BrickAtlas.h
/// @brief The volume as the GPU gets it when one dense brick would have to be downsampled:
/// only the 8^3 blocks whose samples vary, each with the one-voxel apron that trilinear
/// filtering reads past its upper faces, packed as 9^3-texel slots into one 3D texture, and a
/// table over the active box naming each block's slot or its constant value. CPU side only.
#pragma once

#include <openvdb/openvdb.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <vector>

namespace vdbhatch::view {

constexpr int kAtlasBlock = 8;  ///< voxels per block and axis: one VDB leaf
constexpr int kAtlasSlot = 9;   ///< texels per slot and axis: the block and its +1 apron

/// A sample as both textures store it: 16-bit, 0 at @a lo, 65535 at lo + 65535 / scale;
/// anything not finite stores 0. The one place the value mapping is written.
inline std::uint16_t quantizeSample(double v, double lo, double scale) {
    const double u = std::isfinite(v) ? (v - lo) * scale : 0.0;
    return static_cast<std::uint16_t>(std::lround(std::clamp(u, 0.0, 65535.0)));
}

struct BrickAtlas {
    openvdb::Coord firstBlock;  ///< block coordinates (voxel / 8) of table entry (0, 0, 0)
    openvdb::Coord tableSize;   ///< blocks per axis the table covers
    openvdb::Coord slots;       ///< slots per axis of the atlas texture
    std::size_t usedSlots = 0;  ///< blocks stored; the rest of the table is constant
    /// RGBA16UI per block, x fastest: the slot's x, y, z and 1, or the constant sample and 0.
    std::vector<std::uint16_t> table;
    /// Per block, x fastest: the smallest and largest sample its slot (or constant) holds,
    /// which bound every trilinear sample taken inside the block. Kept on the CPU: the GPU
    /// gets one code per block from them (EmptySpace.h).
    std::vector<std::uint16_t> ranges;
    /// The atlas texture, R16, (9 slots.x) x (9 slots.y) x (9 slots.z), x fastest.
    std::vector<std::uint16_t> texels;
    /// RGBA16UI per slot, x fastest: the table coordinates of the block it holds and 1 (0 for
    /// a slot left empty), so a pass over the atlas finds each texel's voxel.
    std::vector<std::uint16_t> slotBlocks;

    openvdb::Coord atlasSize() const {
        return openvdb::Coord(slots.x() * kAtlasSlot, slots.y() * kAtlasSlot,
                              slots.z() * kAtlasSlot);
    }
    /// Bytes the four textures take: the table, the atlas, the slots' blocks, and the
    /// blocks' codes (one byte each).
    std::size_t bytes() const {
        return (table.size() + texels.size() + slotBlocks.size()) * sizeof(std::uint16_t) +
               ranges.size() / 2;
    }
};

struct AtlasLimits {
    int maxSize = 2048;                            ///< GL_MAX_3D_TEXTURE_SIZE
    std::size_t maxBytes = std::size_t(1) << 30;   ///< every texture of bytes()
    std::size_t maxBlocks = std::size_t(1) << 24;  ///< table entries
};

/// Packs the blocks of @a grid over the voxels of @a box (its active box) whose 9^3 samples
/// (the block and one voxel past its upper faces) are not all the same once quantized for
/// [@a lo, @a lo + 65535 / @a scale]. Samples are the grid's values, read from its leaves, its
/// tiles and its background, so a block's slot holds what the dense brick's texels would at
/// factor 1. Returns nothing when the table or the atlas exceeds @a limits.
std::optional<BrickAtlas> buildBrickAtlas(const openvdb::FloatGrid& grid,
                                          const openvdb::CoordBBox& box, double lo, double scale,
                                          const AtlasLimits& limits);

}  // namespace vdbhatch::view
