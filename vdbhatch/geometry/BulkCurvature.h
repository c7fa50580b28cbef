/// @file BulkCurvature.h
/// @brief Curvature at every voxel of a volume, in parallel over its leaves: the principal
/// curvatures, or the magnitudes the statistics hierarchy keeps.
#pragma once

#include <vdbhatch/geometry/Curvature.h>

#include <functional>
#include <tuple>

namespace vdbhatch {

/// Calls @a visit for every leaf with k1, k2 and flags at its 512 voxels (by linear offset;
/// inactive voxels are left zero, so test the leaf's value mask). Directions are not computed:
/// they are evaluated where strokes go (docs/ARCHITECTURE.md: work follows the surface). Leaves
/// run in parallel (TBB), so @a visit must be safe to call concurrently for different
/// leaves. Active tiles are constant regions with no surface and are skipped.
void forEachLeafCurvature(
    const Volume& volume, const KernelSpec& kernel,
    const std::function<void(const FloatLeaf&, const CurvatureValues*)>& visit);

/// |gradient| (world units) and |mean curvature| (1 / world length) at a leaf's 512 voxels,
/// by linear offset.
struct LeafMagnitudes {
    alignas(32) float gradient[FloatLeaf::SIZE];
    alignas(32) float meanCurvature[FloatLeaf::SIZE];
};

/// The order in which forEachLeafMagnitudes sweeps leaves side by side (by y, then z, then
/// x): a caller that lays out what the leaves merge into in this order keeps a run's merges
/// in neighbouring memory.
inline bool sweepsBefore(const openvdb::Coord& a, const openvdb::Coord& b) {
    return std::make_tuple(a[1], a[2], a[0]) < std::make_tuple(b[1], b[2], b[0]);
}

/// Calls @a visit for every leaf with the magnitudes at all its voxels, active or not: what
/// the statistics hierarchy keeps. As principalCurvatureValues has it, the curvature is 0
/// where the gradient is at most CurvatureOptions' minGradient, and a magnitude that is not
/// finite is 0. What forEachLeafDerivatives and principalCurvatureValues give, to rounding
/// (tested), and faster: leaves side by side along x are swept as one run,
/// so the kernel's reach is summed once per run rather than per leaf; the passes skip the
/// value and keep their sums in vector registers; and the mean curvature comes from its
/// closed form (docs/SCALE.md, "The statistics hierarchy's cost"). Leaves run in parallel (TBB);
/// @a visit must be safe to call concurrently for different leaves, but two leaves visited at
/// once always lie two or more leaves apart along some axis, so a caller may merge, without
/// atomics, into what only neighbouring leaves share.
///
/// Double precision, as the other passes: in single precision the magnitudes in the tail of
/// the kernel beside an edge (a gradient of 1e-6 of the values' range, summed from products
/// of the edge's full size) were off by half, and those decide some regions' maxima.
void forEachLeafMagnitudes(
    const Volume& volume, const KernelSpec& kernel,
    const std::function<void(const FloatLeaf&, const LeafMagnitudes&)>& visit);

}  // namespace vdbhatch
