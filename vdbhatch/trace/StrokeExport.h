/// @file StrokeExport.h
/// @brief Strokes for other tools: Wavefront OBJ (one `l` record per stroke, vertices in
/// stroke order, as line-art importers expect), binary PLY (vertices with normals and
/// texture coordinate, one edge per segment) and VTK XML PolyData for ParaView.
#pragma once

#include <vdbhatch/trace/StrokeSet.h>

#include <iosfwd>

namespace vdbhatch {

/// `v x y z` per point and `l i j k ...` per stroke (1-based; a closed stroke repeats its
/// first vertex at the end). Cross-hatches are in a group of their own (`g cross`).
void writeObj(std::ostream& out, const StrokeSet& set);

/// binary_little_endian PLY: vertex x y z nx ny nz (float) s (float texcoord) and
/// edge vertex1 vertex2 (int) for every segment.
void writePly(std::ostream& out, const StrokeSet& set);

/// VTK XML PolyData (.vtp, ParaView's format for lines): one polyline cell per stroke of two
/// points or more (a closed stroke repeats its first point, as in the OBJ), Float64 points,
/// and the point arrays Normals (the active normals), texcoord (the active texture
/// coordinate) and kind (the stroke's LineKind code, Int32); inline binary (base64) arrays
/// with 64-bit headers, uncompressed.
void writeVtp(std::ostream& out, const StrokeSet& set);

}  // namespace vdbhatch
