/// @file DrawingWriter.h
/// @brief A Drawing as SVG (written here, with one named Inkscape layer per kind of line, so
/// an editor can select all cross-hatches at once), or as PDF or PNG through Cairo.
#pragma once

#include <vdbhatch/draw/LineDrawing.h>

#include <ostream>
#include <string>
#include <vector>

namespace vdbhatch {

enum class DrawingFormat { Svg, Pdf, Png };

/// The format a file name's extension (.svg, .pdf, .png, any case) names; throws a usage
/// Error for anything else.
DrawingFormat drawingFormatFor(const std::string& path);
const char* drawingFormatName(DrawingFormat format);

/// The filled outline of a line of varying width: one ring for an open line (one side out,
/// the other back), two for a closed one (outer and inner, opposite windings), so the
/// nonzero rule fills exactly the line.
std::vector<std::vector<openvdb::Vec2d>> outlineRings(const DrawnPath& path);

/// Writes @a drawing to @a out; throws an output Error when Cairo or the stream fails.
/// Hatches and cross-hatches are filled outlines, silhouettes stroked centrelines; PNG has a
/// white background, SVG and PDF none.
void writeDrawing(std::ostream& out, const Drawing& drawing, DrawingFormat format);

/// Every drawn line of @a drawing, its visible parts only, in world space as Wavefront OBJ:
/// `# eye X Y Z` (the camera) as the first line, then for each kind that has lines `g NAME`
/// (`g hatch`, `g cross`, `g silhouette`, ...) with a `v` per point and an `l` per path (a
/// closed path repeats its first index). Projected with the drawing's camera, the points are
/// the SVG's; users and tests check a drawing in 3D with it.
void writeLinesObj(std::ostream& out, const Drawing& drawing);

}  // namespace vdbhatch
