/// @file FeatureLines.h
/// @brief Ridge and valley lines of an iso-surface, independent of the view: where |k1| is
/// largest along its own direction e1, on convex parts (ridges) and concave ones (valleys)
/// (Ohtake et al. 2004; Kindlmann et al. 2003). Found from the kernel's reconstruction with
/// its third derivatives, as zero sets on the iso-surface mesh, and stored in stroke files as
/// lines of their own kinds.
#pragma once

#include <vdbhatch/Volume.h>
#include <vdbhatch/geometry/Kernel.h>
#include <vdbhatch/geometry/MeshRegions.h>
#include <vdbhatch/geometry/SurfaceMesh.h>
#include <vdbhatch/trace/StrokeSet.h>

#include <array>
#include <string>

namespace vdbhatch {

struct FeatureLineOptions {
    bool ridges = false, valleys = false;  ///< which lines to find (`--lines`)
    /// A line is kept when the integral of |k1| along it (the angle the surface turns through
    /// across the line, summed along it; Ohtake's strength) reaches this many radians.
    double minStrength = 1.5;
    /// A point counts only where the surface bends clearly more one way than the other:
    /// |k1| - |k2| >= minAnisotropy |k1| (umbilics have no e1, cylinders' k1 does not peak).
    double minAnisotropy = 0.3;
    /// ... and where |k1| is at least this, in 1 / voxels: a line that bends less would need
    /// more than minStrength x 32 voxels to count, and flat faces' noise stays out.
    double minCurvatureVoxels = 1.0 / 32.0;
    /// ... and where |k1| stands out: at prominenceVoxels either side along e1 on the surface,
    /// |k1| is lower by at least this fraction of its value on both sides. A constant |k1| (a
    /// cylinder) has none, and the small periodic bumps that quantization leaves in it stay
    /// under it, while a crease's fillet falls to the flat faces' zero.
    double minProminence = 0.1;
    double prominenceVoxels = 4.0;
    /// Lines shorter than this many voxels are dropped.
    double minLengthVoxels = 3.0;
};

/// What traceFeatureLines found. The mesh is taken one region at a time: its triangles are
/// the whole mesh's, each once, while a vertex on a region's border counts in every region
/// that meshes it.
struct FeatureLineStats {
    std::size_t meshVertices = 0, meshTriangles = 0;
    std::size_t candidates = 0;  ///< vertices with a defined, peaked |k1| (third derivatives taken)
    /// Zero-set segments, and the curves they chain into that are long enough to hold a line
    /// (minLengthVoxels).
    std::size_t segments = 0, curves = 0;
    std::size_t runs =
        0;  ///< prominent runs of the curves: the lines the length and strength judge
    std::array<std::size_t, 2> kept{};  ///< ridges, valleys
    double seconds = 0.0;  ///< all of it: meshing, curvature at the vertices, measuring the runs
    double meshSeconds = 0.0, vertexSeconds = 0.0, measureSeconds = 0.0;
};

/// Sets the kinds @a options finds from a `--lines` list: "ridges", "valleys" (also
/// "ridge", "valley"), comma-separated, or "none"; a usage error for anything else.
void parseFeatureLines(const std::string& list, FeatureLineOptions& options);
/// The list parseFeatureLines reads back: "ridges,valleys", "ridges", "valleys" or "none".
std::string featureLinesName(const FeatureLineOptions& options);

/// The kernel feature lines are found with when strokes are traced with @a tracing: the
/// kernel itself unless it has negative lobes (bspline-qi, catmull-rom) or is not C2
/// (central), which get the cubic B-spline. Third derivatives turn a sharpening kernel's
/// ringing beside a crease into two ridges (a rounded box's float level set under bspline-qi
/// gave 24 ridges for 12 edges, each off the fillet's mid-line; the B-spline gives 12 on it).
KernelSpec featureLineKernel(const KernelSpec& tracing);

/// Ridge and valley lines of @a volume's iso-surface at @a iso, found with
/// featureLineKernel(@a kernel), as strokes of kinds Ridge and Valley: points on that
/// kernel's surface with their outward normals, texture coordinates 0 to 1 along each line.
/// @a surface is @a kernel's reconstruction (reconstructedGrid), meshed at @a iso: the
/// surface the strokes and drawings use. Found as the contours are (MeshRegions): one region
/// of 2^@a regionLog2 voxels of the mesh at a time, curves too short to hold a line let go as
/// each region is done, refused under @a memoryLimit (bytes, 0: none) before a region's mesh
/// or the chaining that would pass it. The same lines for any regions and thread count.
StrokeSet traceFeatureLines(const Volume& volume, const openvdb::FloatGrid& surface, double iso,
                            const KernelSpec& kernel, const FeatureLineOptions& options,
                            FeatureLineStats* stats = nullptr,
                            int regionLog2 = MeshRegions::kDefaultLog2,
                            std::size_t memoryLimit = 0);

/// Appends @a curve to @a set as strokes of @a kind: 65535 points at most per stroke (the
/// stroke file's limit), texture coordinates 0 to 1 along each, cones from the normals.
void appendCurveStrokes(const MeshCurve& curve, LineKind kind, StrokeSet& set);

/// Appends @a lines to @a set (strokes and points; the source stays @a set's).
void appendStrokes(StrokeSet& set, const StrokeSet& lines);

}  // namespace vdbhatch
