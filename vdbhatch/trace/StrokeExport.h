/// @file StrokeExport.h
/// @brief Strokes for other tools: Wavefront OBJ (one `l` record per stroke, vertices in
/// stroke order, as line-art importers expect) and binary PLY (vertices with normals and
/// texture coordinate, one edge per segment).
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

}  // namespace vdbhatch
