/// @file Occlusion.h
/// @brief Whether the iso-surface hides a point from an eye: a ray march in the volume on the
/// CPU, skipping 8^3 regions whose value range cannot hold the iso-value, for vector
/// drawings (hidden-line removal) where a depth buffer's pixels are not fine enough.
#pragma once

#include <openvdb/openvdb.h>
#include <vdbhatch/Volume.h>

#include <memory>

namespace vdbhatch {

/// The value range of every 8^3 region of cells (corner voxels 8r .. 8r + 8 inclusive),
/// so any trilinear sample in a region lies within it. Stored sparsely for the regions at or
/// next to the tree's leaves; elsewhere the tree holds tiles and the range is that of the
/// eight corners, exactly. Built once, shared read-only by every thread's Occluder.
class RegionRanges {
public:
    /// The march box is @a extent's (by default @a grid's): the grid a reconstructed surface
    /// was made from, whose leaves the surface replaced by tiles where it cannot be.
    explicit RegionRanges(const openvdb::FloatGrid& grid,
                          const openvdb::FloatGrid* extent = nullptr);
    /// With the march box from @a extent, marchExtent's of the grid the surface was made
    /// from, taken before that grid was trimmed (trimToSurfaceReach).
    RegionRanges(const openvdb::FloatGrid& grid, const openvdb::CoordBBox& extent);

    /// Range of region @a r (region coordinates: index >> 3), using @a acc for tile regions.
    openvdb::Vec2f range(const openvdb::Coord& r, openvdb::FloatGrid::ConstAccessor& acc) const;
    /// Index-space box outside which nothing can hide anything (all background).
    const openvdb::BBoxd& marchBox() const { return mBox; }
    std::size_t storedRegions() const { return mStored; }

private:
    using RangeTree = openvdb::tree::Tree4<openvdb::Vec2f, 4, 3, 3>::Type;
    std::shared_ptr<const RangeTree> mTree;
    openvdb::BBoxd mBox;
    std::size_t mStored = 0;
};

/// The index box of @a grid's active voxels and leaves, which a march box is grown from.
openvdb::CoordBBox marchExtent(const openvdb::FloatGrid& grid);

struct OcclusionOptions {
    /// Index units along the ray from the point that are not searched: the surface the
    /// point lies on must not hide it (the viewer's depth bias is one voxel too).
    double bias = 1.0;
    double step = 0.5;  ///< march step in straddling regions, index units
};

/// Answers occlusion queries for one thread (holds accessors; copy one per thread).
class Occluder {
public:
    /// @a iso and @a polarity say which side is the object; @a grid and @a ranges must
    /// outlive the occluder.
    Occluder(const openvdb::FloatGrid& grid, const RegionRanges& ranges, double iso,
             Polarity polarity, const OcclusionOptions& options = {});
    Occluder(const Occluder& other);
    Occluder& operator=(const Occluder&) = delete;

    /// True when the segment from world point @a p towards world point @a eye (beyond the
    /// bias) passes through the object.
    bool hidden(const openvdb::Vec3d& p, const openvdb::Vec3d& eye);

    /// True where value @a v is inside the object.
    bool inside(float v) const { return mSign * (v - mIso) > 0.f; }

private:
    const openvdb::FloatGrid* mGrid;
    const RegionRanges* mRanges;
    openvdb::FloatGrid::ConstAccessor mAcc;
    float mIso, mSign;
    OcclusionOptions mOptions;
};

}  // namespace vdbhatch
