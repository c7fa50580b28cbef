/// @file SeedPlacer.h
/// @brief Data-driven seed placement for one iso-value (the paper's section 4.1): a depth-first
/// walk of the statistics hierarchy, at most one seed per cell with a probability from
/// gradient and curvature, decided by a hash so seeds stay put across runs and thread counts.
#pragma once

#include <vdbhatch/hierarchy/StatisticsHierarchy.h>

#include <cstdint>
#include <iosfwd>
#include <vector>

namespace vdbhatch {

/// A usage Error unless @a density (the `--density` option) is a finite number >= 0.
void checkSeedDensity(double density);

struct SeedOptions {
    /// The mean seed probability over the cells the surface passes through: about this
    /// fraction of them get a seed, more where the surface is steep and bent, fewer where it
    /// is faint and flat. 0.1 gives 30K seeds on engine.nrrd, the paper's 20K to 50K strokes.
    double density = 0.1;
    /// Regions whose largest |mean curvature| times the voxel size is below this are skipped:
    /// on (nearly) planar parts no meaningful principal directions exist. 0 keeps them all.
    double minMeanCurvature = 2e-3;
    /// The paper's dense mode for low-resolution data (its Figure 6, right): a seed in every
    /// cell the iso-surface passes through, no curvature cut.
    bool dense = false;
    /// Mixed into the hash: another value gives another, equally stable, arrangement.
    std::uint64_t userSeed = 0;
    /// Seeds sit this far (voxels) outside the surface, on its front side.
    double frontOffset = 0.02;
    /// Placement accepts a point within this distance (voxels) of the target offset.
    double tolerance = 0.01;
};

struct Seed {
    openvdb::Vec3d position{0.0};  ///< world space, just outside the object
    openvdb::Vec3d normal{0.0};    ///< unit, out of the object
    openvdb::Coord cell;           ///< the cell it was placed for (index of its lowest corner)
    float probability = 0.f;       ///< the cell's seed probability
};

struct SeedStats {
    std::size_t regionsVisited = 0;  ///< regions of every level the walk looked at
    std::size_t cellsWithSurface = 0;
    std::size_t cellsDrawn = 0;  ///< cells whose hash fell under their probability
    std::size_t dropped = 0;     ///< drawn cells whose seed could not reach the surface
};

/// A uniform number in [0, 1) from a cell and a user seed (splitmix64 finaliser): the same
/// cell always draws the same number, whatever the view, thread count or walk order.
double cellHash(const openvdb::Coord& cell, std::uint64_t userSeed);

/// The relative seed weight of a level-1 region: sqrt(g) (0.25 + 0.75 k) with g its largest
/// |gradient| over @a gradientScale (the largest among the regions the surface passes
/// through) and k its largest |mean curvature| times the voxel size over 0.2 (a radius of
/// curvature of 5 voxels or less gives full weight).
double seedWeight(const RegionStats& region, double gradientScale, double voxel);

/// The probability of a seed in each surface cell of a region: density times its weight over
/// the mean weight of all surface cells, clamped to 1, so that density is the fraction of the
/// surface's cells that get a seed (less where clamping bites). Documented in docs/SEEDING.md.
double seedProbability(const RegionStats& region, double gradientScale, double meanWeight,
                       double voxel, const SeedOptions& options);

/// Places seeds for @a iso, in parallel over regions; the result is sorted by cell so it is
/// the same for any thread count.
std::vector<Seed> placeSeeds(const Volume& volume, const StatisticsHierarchy& hierarchy, double iso,
                             const KernelSpec& kernel, const SeedOptions& options,
                             SeedStats* stats = nullptr);

/// Writes "x,y,z,nx,ny,nz,i,j,k,probability", one row per seed.
void writeSeedsCsv(std::ostream& out, const std::vector<Seed>& seeds);

}  // namespace vdbhatch
