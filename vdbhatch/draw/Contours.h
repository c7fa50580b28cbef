/// @file Contours.h
/// @brief Occluding contours of an iso-surface seen from an eye: where the surface normal is
/// perpendicular to the view ray, found in object space on the iso-surface's mesh (after
/// Burns et al. 2005, "Line drawings from volume data"), so they are resolution-independent
/// curves a vector drawing can hold.
#pragma once

#include <openvdb/openvdb.h>
#include <vdbhatch/Volume.h>
#include <vdbhatch/geometry/Derivatives.h>
#include <vdbhatch/geometry/SurfaceMesh.h>
#include <vdbhatch/util/Ranks.h>

#include <vector>

namespace vdbhatch {

/// One contour curve: world points on the surface with the outward normals there.
using ContourLine = MeshCurve;

struct ContourStats {
    std::size_t meshVertices = 0, meshFaces = 0, segments = 0;  ///< faces: triangles
};

/// The zero set of n.v (n the outward normal from @a normals' gradient, v towards @a eye) on
/// the triangles of @a surface's iso-surface mesh (meshIsoSurface), linear on each triangle
/// and chained across shared edges into curves (MeshZeroSet). @a surface is what the strokes'
/// kernel reconstructs (reconstructedGrid); @a normals samples the original grid with that
/// kernel and is copied per thread. Deterministic for any thread count, and for any number
/// of @a ranks, which each take the normals of a contiguous share of the mesh's vertices and
/// gather the rest (collective when given; every rank meshes the whole surface). Includes
/// the contours behind the surface; hiding them is the caller's job.
std::vector<ContourLine> traceContours(const openvdb::FloatGrid& surface, double iso,
                                       Polarity polarity, const DerivativeSampler& normals,
                                       const openvdb::Vec3d& eye, ContourStats* stats = nullptr,
                                       Ranks* ranks = nullptr);

}  // namespace vdbhatch
