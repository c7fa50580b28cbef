/// @file StrokeFile.h
/// @brief The native stroke file (.strokes, docs/FORMAT.md): a header saying where the
/// strokes came from, a stroke table, and per-point arrays quantized into GPU vertex formats
/// (unsigned-normalized 16-bit positions and texture coordinate, 2_10_10_10 normals) so a
/// viewer can upload them as they are; CRC-32 at the end. The reader checks everything.
#pragma once

#include <vdbhatch/trace/StrokeSet.h>

#include <cstdint>
#include <string>
#include <vector>

namespace vdbhatch {

/// Version 2 added the table of line kinds (docs/FORMAT.md); version 1 files still read, as
/// hatches and cross-hatches.
constexpr std::uint32_t kStrokeFileVersion = 2;

/// One point as stored: x, y, z as unorm16 in the file's quantization box, t as unorm16 of
/// (texcoord + 1) / 2. Upload as 4 x GL_UNSIGNED_SHORT, normalized.
struct PackedPoint {
    std::uint16_t x, y, z, t;
};

/// One stroke as stored (16 bytes).
struct PackedStroke {
    std::uint32_t first;
    std::uint16_t count;
    std::uint8_t kind;          ///< LineKind (the file's code, mapped through its kind table)
    std::uint8_t flags;         ///< bit 0: closed
    std::int16_t axis[3];       ///< cone axis, snorm16
    std::int16_t cosHalfAngle;  ///< snorm16, rounded down so the cone holds the stored normals
};

/// The arrays of a stroke file, and the box the positions are quantized in.
struct PackedStrokes {
    openvdb::Vec3d boxMin{0.0}, boxMax{0.0};  ///< world space
    std::vector<PackedStroke> strokes;
    std::vector<PackedPoint> points;
    std::vector<std::uint32_t> normals;  ///< GL_INT_2_10_10_10_REV: x bits 0-9, y 10-19, z 20-29

    /// World position of point @a i.
    openvdb::Vec3d position(std::size_t i) const;
};

/// Quantization: positions within half a unit of 1/65535 of the box on each axis, texture
/// coordinates within 1/65535, normals within 0.12 degrees.
std::uint32_t packNormal(const openvdb::Vec3f& n);
openvdb::Vec3f unpackNormal(std::uint32_t packed);  ///< normalised

/// Quantizes @a set; each cone is recomputed from the quantized normals so it holds them.
/// Throws an input Error when the strokes span more than 65535 / 8 voxels along an axis, where
/// 16 bits no longer hold a position to 1/8 voxel (docs/FORMAT.md).
PackedStrokes packStrokes(const StrokeSet& set);
/// The strokes as floats again (positions, normals, texcoords and cones as stored).
StrokeSet unpackStrokes(const PackedStrokes& packed, const StrokeSource& source);

/// The whole file in memory.
std::vector<unsigned char> encodeStrokeFile(const StrokeSet& set);
/// Parses and validates a file's bytes; throws an input Error naming @a what and the fault.
StrokeSet decodeStrokeFile(const unsigned char* data, std::size_t size, const std::string& what);
/// The packed arrays and source of a file's bytes, validated as decodeStrokeFile does.
PackedStrokes decodePackedStrokeFile(const unsigned char* data, std::size_t size,
                                     const std::string& what, StrokeSource* source = nullptr);

/// Writes atomically (temp file and rename); @a input, if given, must not be the same file.
/// Returns the file's size in bytes.
std::size_t writeStrokeFile(const std::string& path, const StrokeSet& set,
                            const std::string& input = "");
StrokeSet readStrokeFile(const std::string& path);

}  // namespace vdbhatch
