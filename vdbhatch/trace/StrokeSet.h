/// @file StrokeSet.h
/// @brief Traced strokes in memory: per point a position, the surface normal and the texture
/// coordinate; per stroke its points, kind and cone of normals; and where they came from.
#pragma once

#include <openvdb/openvdb.h>
#include <vdbhatch/LineKind.h>
#include <vdbhatch/Volume.h>

#include <cstdint>
#include <string>
#include <vector>

namespace vdbhatch {

/// A cone that holds a set of unit vectors: every n has n.axis >= cosHalfAngle.
struct NormalCone {
    openvdb::Vec3f axis{0, 0, 1};
    float cosHalfAngle = 1.f;  ///< -1: the normals do not fit in any narrower cone

    bool contains(const openvdb::Vec3f& n) const { return n.dot(axis) >= cosHalfAngle; }
};

/// The cone around the normalised mean of @a normals that holds them all, widened by a
/// little so rounding never puts a member outside; cosHalfAngle = -1 when the mean vanishes.
NormalCone coneOfNormals(const openvdb::Vec3f* normals, std::size_t count);

struct Stroke {
    std::uint32_t first = 0;  ///< index of its first point
    std::uint32_t count = 0;  ///< points, in drawing order (a line strip)
    LineKind kind = LineKind::Hatch;
    bool closed = false;  ///< the stroke came back to its seed: last point joins the first
    NormalCone cone;
};

/// What the strokes were traced from, carried into the stroke file.
struct StrokeSource {
    std::string gridName;
    double iso = 0.0;
    Polarity polarity = Polarity::LevelSet;
    openvdb::math::Mat4d indexToWorld = openvdb::math::Mat4d::identity();  ///< column vectors
    openvdb::CoordBBox indexBox;  ///< the grid's active voxels
    std::string options;          ///< the options used, as a JSON object
};

/// The source of strokes traced on @a volume at @a iso (options left empty).
StrokeSource strokeSourceFor(const Volume& volume, double iso);

/// Empty when @a source names a grid placed as @a grid is: the same index-to-world map (to
/// 1e-6 of its largest entry) and, with @a compareBoxes, the same active box. Otherwise what
/// differs, for a message.
std::string gridMismatch(const StrokeSource& source, const openvdb::FloatGrid& grid,
                         bool compareBoxes = true);

struct StrokeSet;
/// Throws an input Error unless @a set was traced on @a grid: the same placement (gridMismatch;
/// an empty set has no box to compare) and, where the options record one, the same
/// volumeFingerprint. Strokes from another scan with the same box were drawn as garbage. The
/// paths name the files in the message.
void checkTracedOn(const StrokeSet& set, const openvdb::FloatGrid& grid,
                   const std::string& strokesPath, const std::string& volumePath);

struct StrokeSet;
/// @a set cut to the world box @a box: a stroke that leaves the box is split into the runs of
/// two or more points inside it (no longer closed), points outside are dropped. Strokes
/// traced on a cropped volume (Volume::crop) come out of hatching this way.
StrokeSet clipStrokes(const StrokeSet& set, const openvdb::BBoxd& box);

struct StrokeSet {
    StrokeSource source;
    std::vector<Stroke> strokes;
    std::vector<openvdb::Vec3d> positions;  ///< world space
    std::vector<openvdb::Vec3f> normals;    ///< unit, out of the object
    /// Signed arc length from the seed over the stroke's length: the seed at 0, the two ends
    /// at -a and b with a + b = 1.
    std::vector<float> texcoords;

    std::size_t crossCount() const;
    /// Axis-aligned bounds of every point (empty when there are none).
    openvdb::BBoxd bounds() const;
};

}  // namespace vdbhatch
