/// @file EmptySpace.h
/// @brief Empty-space leaping for the volume pass: what a ray does in each block of the range
/// grid (the dense brick's 8^3 texel blocks, or the atlas table's), and how far it may leap
/// from an empty one without passing a block it must look into. CPU side only; the codes go
/// to the GPU as one R8UI texel per block (volume.frag reads them).
#pragma once

#include <openvdb/openvdb.h>

#include <cstdint>
#include <vector>

namespace vdbhatch::view {

/// Per block: march it (it may hold what the rays look for), hit it at entry (first hit
/// only: every sample inside it is inside the object), or, from kFirstLeap up, empty, as is
/// every block within code - kFirstLeap blocks of it (Chebyshev distance), so a ray may leave
/// that whole cube in one step.
enum BlockCode : std::uint8_t { kMarchBlock = 0, kSolidBlock = 1, kFirstLeap = 2 };

/// What the rays look for, in texture units (the value mapped to [0, 1]).
struct RayTarget {
    /// DVR: blocks whose range meets [iso - window, iso + window] are marched, the rest are
    /// empty. Otherwise the first hit: blocks whose range holds iso are marched, those wholly
    /// inside the object are solid, the rest empty.
    bool dvr = false;
    float iso = 0.5f;
    float window = 0.f;
    /// +1: the object is where value < iso (level sets), -1: where value > iso.
    float outside = -1.f;

    bool operator==(const RayTarget& o) const {
        return dvr == o.dvr && iso == o.iso && window == o.window && outside == o.outside;
    }
};

/// The code of every block from its value range (RG16, x fastest, as the range grid stores
/// it: BrickAtlas::ranges, or the dense brick's), over @a blocks blocks.
std::vector<std::uint8_t> blockCodes(const std::vector<std::uint16_t>& ranges,
                                     const openvdb::Coord& blocks, const RayTarget& target);

}  // namespace vdbhatch::view
