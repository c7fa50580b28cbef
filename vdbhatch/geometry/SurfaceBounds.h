/// @file SurfaceBounds.h
/// @brief Where an iso-surface lies: the box of the voxels it passes between. Cameras frame
/// it, so that an object in faint background or in a large padded box fills the picture.
#pragma once

#include <openvdb/openvdb.h>

namespace vdbhatch {

/// The index box of the voxels at either end of a grid edge the @a iso surface crosses (one
/// value below @a iso, the other not), over every leaf voxel and its neighbours; empty when
/// the surface crosses no edge. An active tile on the other side of @a iso from the
/// background counts whole (a dense volume's uniform region, pruned: its faces may be
/// surface where it touches another tile). Inactive tiles do not: a level set's inside is
/// enclosed by its band, or is a half-space. Work follows the leaves and tiles, not the box.
openvdb::CoordBBox isoSurfaceVoxels(const openvdb::FloatGrid& grid, double iso);

/// The world-space box holding the eight corners of @a box under @a grid's transform, so
/// that a rotated or sheared transform is framed whole.
openvdb::BBoxd worldBounds(const openvdb::FloatGrid& grid, const openvdb::CoordBBox& box);

}  // namespace vdbhatch
