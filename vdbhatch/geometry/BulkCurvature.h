/// @file BulkCurvature.h
/// @brief Principal curvatures at every active voxel of a volume, in parallel over its leaves.
#pragma once

#include <vdbhatch/geometry/Curvature.h>

#include <functional>

namespace vdbhatch {

/// Calls @a visit for every leaf with k1, k2 and flags at its 512 voxels (by linear offset;
/// inactive voxels are left zero, so test the leaf's value mask). Directions are not computed:
/// they are evaluated where strokes go (docs/ARCHITECTURE.md: work follows the surface). Leaves
/// run in parallel (TBB), so @a visit must be safe to call concurrently for different
/// leaves. Active tiles are constant regions with no surface and are skipped.
void forEachLeafCurvature(
    const Volume& volume, const KernelSpec& kernel,
    const std::function<void(const FloatLeaf&, const CurvatureValues*)>& visit);

}  // namespace vdbhatch
