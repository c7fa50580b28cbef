/// @file SuggestiveContours.h
/// @brief Suggestive contours of an iso-surface seen from an eye (DeCarlo et al. 2003,
/// "Suggestive contours for conveying shape"): where the radial curvature kr, the normal
/// curvature in the direction of the view projected onto the tangent plane, is zero and
/// grows towards the viewer. They continue the occluding contours into the places that
/// would become contours from a nearby view, such as the inside of a torus's hole. Found on
/// the iso-surface mesh as the contours are (after Burns et al. 2005).
#pragma once

#include <vdbhatch/Volume.h>
#include <vdbhatch/geometry/Derivatives.h>
#include <vdbhatch/geometry/MeshRegions.h>
#include <vdbhatch/geometry/SurfaceMesh.h>
#include <vdbhatch/util/Ranks.h>

#include <vector>

namespace vdbhatch {

struct SuggestiveOptions {
    /// D_w kr, kr's rate of change along the view's projection w, at least this, in units of
    /// 1 / voxel^2 (DeCarlo's t_d): weaker zeros are inflections of noise.
    double minDerivative = 2e-3;
    /// Only where the surface faces the eye at least this much: n.v (v the unit view
    /// direction) above it. Nearer the contour kr's zeros bunch up along it.
    double minFacing = 0.1;
    /// Curves shorter than this many voxels are dropped: noise on a flat face crosses kr = 0
    /// in short squiggles everywhere, as steeply as a real suggestive contour does.
    double minLengthVoxels = 4.0;
};

using SuggestiveStats = ZeroSetCounts;

/// The suggestive contours of @a surface's iso-surface at @a iso seen from @a eye, with
/// curvature from @a curvature (the original grid with the drawing's kernel, copied per
/// thread): zeros of kr on front-facing triangles (n.v > minFacing) where D_w kr exceeds
/// minDerivative, chained into curves with the outward normals, those shorter than
/// minLengthVoxels let go. Includes the curves behind the surface; hiding them is the
/// caller's job. Found as the contours are (traceContours): one region of 2^@a regionLog2
/// voxels of the mesh at a time, each rank a contiguous share of the regions (collective
/// when given), refused under @a memoryLimit before a region's mesh or the chaining that
/// would pass it; the same curves for any regions, thread count and number of @a ranks.
std::vector<MeshCurve> traceSuggestiveContours(
    const openvdb::FloatGrid& surface, double iso, Polarity polarity,
    const DerivativeSampler& curvature, const openvdb::Vec3d& eye,
    const SuggestiveOptions& options = {}, SuggestiveStats* stats = nullptr, Ranks* ranks = nullptr,
    int regionLog2 = MeshRegions::kDefaultLog2, std::size_t memoryLimit = 0);

/// The radial curvature at a surface point with principal curvatures @a k1, @a k2 along
/// @a e1, @a e2, seen along unit @a view (towards the eye): II(w, w) / |w|^2 with w the view
/// projected onto the tangent plane; NaN where w vanishes (the surface faces the eye).
double radialCurvature(double k1, double k2, const openvdb::Vec3d& e1, const openvdb::Vec3d& e2,
                       const openvdb::Vec3d& normal, const openvdb::Vec3d& view);

}  // namespace vdbhatch
