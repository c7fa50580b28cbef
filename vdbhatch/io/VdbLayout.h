/// @file VdbLayout.h
/// @brief The structure of a .vdb file, read and checked by vdbhatch before OpenVDB reads any
/// of it.
///
/// OpenVDB's reader trusts every length, count and offset in the file: a string length read
/// from a cut file allocates gigabytes, a flipped bit in a child mask allocates nodes the file
/// cannot hold, and an uncompressed block longer than its node overruns the node's buffer
/// (docs/INPUT.md, "Damaged .vdb files"). readVdbLayout walks the same bytes first, with every
/// length bounded by what is left of the file, so that OpenVDB only ever reads a file whose
/// structure is known to be whole.
#pragma once

#include <openvdb/openvdb.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace vdbhatch {

/// What the layout knows about one grid, from its descriptor, metadata and transform, and,
/// for the scalar grids, from a walk over every node of its tree.
struct VdbGridLayout {
    std::string uniqueName;  ///< as stored, OpenVDB's suffix for repeated names included
    std::string name;        ///< the grid's name
    std::string gridType;    ///< "Tree_float_5_4_3", without the half-float suffix
    std::string valueType;   ///< "float", "vec3s", ...
    bool halfFloat = false;  ///< values stored as half floats
    bool scalar = false;     ///< one of the types vdbhatch reads (float, double, ints, bool)
    std::string instanceOf;  ///< the grid whose tree this one shares; empty if its own
    std::string gridClass;   ///< the "class" metadata: "level set", "fog volume", ...
    std::string mapType;     ///< "UniformScaleMap", ...
    bool linear = false;     ///< the map is linear (not a frustum)
    openvdb::math::Transform::Ptr transform;        ///< null unless linear
    std::optional<std::uint64_t> recordedVoxels;    ///< "file_voxel_count", when written
    std::optional<openvdb::CoordBBox> recordedBox;  ///< "file_bbox_min/max", when written

    /// Filled by the tree walk (scalar grids only).
    bool treeChecked = false;
    std::uint64_t leaves = 0, internalNodes = 0;
    std::uint64_t activeVoxels = 0;  ///< from the masks, active tiles included
};

struct VdbLayout {
    std::uint64_t fileSize = 0;
    std::uint32_t formatVersion = 0;
    std::vector<VdbGridLayout> grids;
};

/// How deep readVdbLayout looks.
enum class VdbCheck {
    Structure,  ///< every length, count, offset, node and block header (what loading needs)
    Payload,    ///< also inflates every zip block to check its checksum (`info --verify`)
};

/// Reads and checks the header, the file's metadata, every grid's descriptor, metadata and
/// transform, and walks the tree of every scalar, non-instanced grid. Throws an input Error
/// naming @a path, what is wrong and the byte where it was found. Formats 222 to 224 (OpenVDB
/// 3 and later) written by io::File are read; other versions and streams are refused.
VdbLayout readVdbLayout(const std::string& path, VdbCheck check = VdbCheck::Structure);

/// The name to give io::File::readGrid for @a grid: the plain name, or OpenVDB's "name[N]"
/// spelling where the name repeats.
std::string readableGridName(const VdbGridLayout& grid);

}  // namespace vdbhatch
