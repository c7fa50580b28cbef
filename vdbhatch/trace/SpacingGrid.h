/// @file SpacingGrid.h
/// @brief Stroke samples binned in a dense grid of cells over a box, for the question that
/// evenly spaced strokes ask at every seed and every step (Jobard & Lefer 1997): is any other
/// stroke of this layer, on this side of the surface, closer than r?
#pragma once

#include <openvdb/openvdb.h>

#include <cstdint>
#include <vector>

namespace vdbhatch {

class SpacingGrid {
public:
    SpacingGrid() = default;
    /// Cells of edge @a cell (world units) over the box [lo, hi]; a coarser edge where that
    /// would take more than @a maxCells cells.
    SpacingGrid(const openvdb::Vec3d& lo, const openvdb::Vec3d& hi, double cell,
                std::size_t maxCells = std::size_t(1) << 24);

    /// Records a stroke sample at @a p with unit normal @a n; one outside the box is dropped.
    void add(const openvdb::Vec3d& p, const openvdb::Vec3d& n);
    /// No sample within @a radius of @a p on the same side of the surface (normals less than
    /// 90 degrees apart: the far side of a thin wall does not count).
    bool clear(const openvdb::Vec3d& p, const openvdb::Vec3d& n, double radius) const;
    /// Forgets every sample, keeping the box.
    void reset();
    /// Forgets every sample and moves the box to start at @a lo (same size).
    void reset(const openvdb::Vec3d& lo) {
        reset();
        mLo = lo;
    }

    std::size_t size() const { return mSamples.size(); }
    double cell() const { return mCell; }

private:
    struct Sample {
        openvdb::Vec3f position, normal;
        std::int32_t next;  ///< the cell's previous sample, or -1
    };

    openvdb::Vec3d mLo{0.0};
    double mCell = 1.0;
    int mDims[3] = {0, 0, 0};
    std::vector<std::int32_t> mHeads;  ///< per cell: its last sample, or -1
    std::vector<std::size_t> mUsed;    ///< cells with samples, for reset()
    std::vector<Sample> mSamples;
};

}  // namespace vdbhatch
