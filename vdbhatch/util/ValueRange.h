/// @file ValueRange.h
/// @brief The smallest and largest values of a grid or volume: its active values, or those and
/// its background.
#pragma once

#include <openvdb/openvdb.h>
#include <vdbhatch/Volume.h>

namespace vdbhatch {

/// The smallest and largest of @a tree's active values (voxels and tiles), as
/// openvdb::tools::minMax gives them, in one vectorized pass over the leaves; NaN counts as
/// neither. An empty MinMax (min > max) when none is active or all are NaN.
openvdb::math::MinMax<float> activeValueRange(const openvdb::FloatTree& tree);
/// The smallest and largest of @a grid's active values and its background (activeValueRange).
openvdb::math::MinMax<float> gridValueRange(const openvdb::FloatGrid& grid);
/// The same for @a volume: knownRange, or gridValueRange when the loader did not record it.
openvdb::math::MinMax<float> valueRange(const Volume& volume);

}  // namespace vdbhatch
