/// @file DirectionField.h
/// @brief A coherent hatching direction over the whole surface (issue 13): the principal
/// directions where |k1 - k2| stands out of the noise, and elsewhere (umbilic, flat and noisy
/// parts) a smooth cross field propagated from them with confidence weights, on coarse cells
/// of the surface's band, in the manner of Hertzmann & Zorin 2000. A part with no confident
/// neighbour in reach follows the isophotes of the light (n x l): on a sphere the strokes
/// ring the axis towards the light. docs/TONE.md has the method and its measurements.
#pragma once

#include <vdbhatch/trace/CurvatureField.h>
#include <vdbhatch/trace/Tone.h>
#include <vdbhatch/util/Ranks.h>

#include <limits>
#include <vector>

namespace vdbhatch {

/// A box in index space (voxel coordinates, not rounded).
struct IndexBox {
    openvdb::Vec3d min{-std::numeric_limits<double>::infinity()};
    openvdb::Vec3d max{std::numeric_limits<double>::infinity()};
    bool contains(const openvdb::Vec3d& p) const {
        return p[0] >= min[0] && p[1] >= min[1] && p[2] >= min[2] && p[0] <= max[0] &&
               p[1] <= max[1] && p[2] <= max[2];
    }
};

struct CoherenceOptions {
    /// |k1 - k2| under max(minAnisotropy, minRelativeAnisotropy |k1|) is noise (confidence
    /// 0); at twice that the principal directions are kept as they are (confidence 1).
    double minAnisotropy = 0.0;  ///< 1 / world units
    double minRelativeAnisotropy = 0.2;
    /// Edge of the cells the field is smoothed and propagated on, world units; rounded to 1,
    /// 2, 4 or 8 voxels.
    double smoothing = 0.0;
    /// Propagation sweeps at most (each reaches one cell further).
    int maxIterations = 32;
    openvdb::Vec3d light = kDefaultLight;  ///< for the isophote fallback
    /// Band voxels outside take no part: where strokes do not go, the data may be an artefact
    /// (a level set's band curling where its box cuts it).
    IndexBox box;
};

struct CoherenceStats {
    std::size_t blocks = 0;           ///< 8^3 blocks computed for the band
    std::size_t bandVoxels = 0;       ///< voxels within 2 voxels of the surface
    std::size_t confidentVoxels = 0;  ///< ... whose principal directions were kept (confidence 1)
    std::size_t cells = 0;            ///< coarse cells holding band voxels
    std::size_t isophoteCells = 0;    ///< ... whose direction came from the light, not the data
    int iterations = 0;               ///< propagation sweeps run
    int labelSweeps = 0;              ///< sweeps that settled which branch is the hatch
    int cellVoxels = 0;               ///< the coarse cells' edge in voxels
};

/// The 8^3 blocks a surface through @a cells (the lowest corners of cells it crosses) needs:
/// those holding any corner of any of the cells, sorted.
std::vector<openvdb::Coord> blocksAround(const std::vector<openvdb::Coord>& cells);

/// The most memory makeCoherent takes over @a blocks band blocks, beyond the cache's own.
std::size_t coherenceBytes(std::size_t blocks, const CoherenceOptions& options, double voxel);

/// Computes @a blocks in @a cache (in parallel), then makes its directions coherent at the
/// voxels within 2 voxels of the iso-surface @a iso, and marks the cache coherent.
/// Deterministic: the result does not depend on the thread count.
/// With @a ranks, each computes the first pass over its share of the blocks (a region: they
/// are sorted) and all gather the cells, so every rank ends with the same field.
void makeCoherent(FieldCache& cache, const std::vector<openvdb::Coord>& blocks, double iso,
                  const CoherenceOptions& options, CoherenceStats* stats = nullptr,
                  Ranks* ranks = nullptr);

}  // namespace vdbhatch
