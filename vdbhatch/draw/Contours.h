/// @file Contours.h
/// @brief Occluding contours of an iso-surface seen from an eye: where the surface normal is
/// perpendicular to the view ray, found in object space on the iso-surface's mesh (after
/// Burns et al. 2005, "Line drawings from volume data"), so they are resolution-independent
/// curves a vector drawing can hold.
#pragma once

#include <openvdb/openvdb.h>
#include <vdbhatch/Volume.h>
#include <vdbhatch/geometry/Derivatives.h>
#include <vdbhatch/geometry/MeshRegions.h>
#include <vdbhatch/geometry/SurfaceMesh.h>
#include <vdbhatch/util/Ranks.h>

#include <vector>

namespace vdbhatch {

/// One contour curve: world points on the surface with the outward normals there.
using ContourLine = MeshCurve;

using ContourStats = ZeroSetCounts;

/// The zero set of n.v (n the outward normal from @a normals' gradient, v towards @a eye) on
/// the triangles of @a surface's iso-surface mesh (meshIsoSurface's), linear on each triangle
/// and chained across shared edges into curves. @a surface is what the strokes' kernel
/// reconstructs (reconstructedSurface); @a normals samples the original grid with that kernel
/// and is copied per thread. The mesh is made one region of 2^@a regionLog2 voxels at a time
/// (MeshRegions), so what it holds is one region's mesh and the zero set, not the whole mesh;
/// the curves are the same for any regions (RegionZeroSet), thread count and number of
/// @a ranks, which each take a contiguous share of the regions and gather the segments
/// (collective when given). Only the curves @a keep accepts come out (all without it), and
/// those it refuses are let go as soon as they are closed. Under @a memoryLimit (bytes, 0:
/// none), refused (exit 3) before the largest region's mesh, before each region's, and before
/// the curves are chained, where what the process holds and what that takes are past it.
/// Includes the contours behind the surface; hiding them is the caller's job.
std::vector<ContourLine> traceContours(const openvdb::FloatGrid& surface, double iso,
                                       Polarity polarity, const DerivativeSampler& normals,
                                       const openvdb::Vec3d& eye, ContourStats* stats = nullptr,
                                       Ranks* ranks = nullptr,
                                       int regionLog2 = MeshRegions::kDefaultLog2,
                                       const RegionZeroSet::Keep& keep = {},
                                       std::size_t memoryLimit = 0);

}  // namespace vdbhatch
