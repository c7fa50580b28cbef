#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/Morphology.h>
#include <tbb/parallel_for.h>
#include <vdbhatch/draw/Occlusion.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace vdbhatch {

namespace {

constexpr int kRegion = 8;  // cells per region edge: the leaf size, so tiles hold whole regions

int floorDiv(int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

openvdb::Coord originOf(const openvdb::Coord& r) {
    return {r[0] * kRegion, r[1] * kRegion, r[2] * kRegion};
}

openvdb::Coord regionOf(const openvdb::Coord& ijk) {
    return {floorDiv(ijk[0], kRegion), floorDiv(ijk[1], kRegion), floorDiv(ijk[2], kRegion)};
}

// A region not stored lies in tiles: every 8-aligned block its 9^3 corner voxels touch is a
// tile (a leaf would have put the region in the store), so the eight corners see them all.
openvdb::Vec2f cornerRange(const openvdb::Coord& r, openvdb::FloatGrid::ConstAccessor& acc) {
    float lo = std::numeric_limits<float>::max(), hi = -lo;
    const openvdb::Coord o = originOf(r);
    for (int c = 0; c < 8; ++c) {
        const float v =
            acc.getValue(o.offsetBy(c & 1 ? kRegion : 0, c & 2 ? kRegion : 0, c & 4 ? kRegion : 0));
        lo = std::min(lo, v);
        hi = std::max(hi, v);
    }
    return {lo, hi};
}

}  // namespace

openvdb::CoordBBox marchExtent(const openvdb::FloatGrid& grid) {
    openvdb::CoordBBox box = grid.evalActiveVoxelBoundingBox();
    openvdb::CoordBBox leaves;
    grid.tree().evalLeafBoundingBox(leaves);
    if (!leaves.empty()) box.expand(leaves);
    return box;
}

RegionRanges::RegionRanges(const openvdb::FloatGrid& grid, const openvdb::FloatGrid* extent)
    : RegionRanges(grid, marchExtent(extent ? *extent : grid)) {}

RegionRanges::RegionRanges(const openvdb::FloatGrid& grid, const openvdb::CoordBBox& box) {
    // The regions at the leaves, and their neighbours, whose cells read the leaves' voxels
    // too: a mask at one voxel per region, dilated (a list of 27 per leaf, sorted, took 600
    // MiB at the peak of a drawing at 2048^3).
    openvdb::MaskTree stored;
    {
        openvdb::tree::ValueAccessor<openvdb::MaskTree> mark(stored);
        for (auto leaf = grid.tree().cbeginLeaf(); leaf; ++leaf) {
            mark.setValueOn(regionOf(leaf->origin()));
        }
    }
    openvdb::tools::dilateActiveValues(stored, 1, openvdb::tools::NN_FACE_EDGE_VERTEX,
                                       openvdb::tools::IGNORE_TILES);
    stored.voxelizeActiveTiles();  // the loop below takes voxels, one region each
    std::vector<openvdb::Coord> regions;
    regions.reserve(stored.activeVoxelCount());
    for (auto r = stored.cbeginValueOn(); r; ++r) regions.push_back(r.getCoord());
    std::vector<openvdb::Vec2f> ranges(regions.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, regions.size(), 64),
                      [&](const auto& range) {
                          auto acc = grid.getConstAccessor();
                          for (std::size_t i = range.begin(); i != range.end(); ++i) {
                              const openvdb::Coord o = originOf(regions[i]);
                              float lo = std::numeric_limits<float>::max(), hi = -lo;
                              for (int x = 0; x <= kRegion; ++x)
                                  for (int y = 0; y <= kRegion; ++y)
                                      for (int z = 0; z <= kRegion; ++z) {
                                          const float v = acc.getValue(o.offsetBy(x, y, z));
                                          lo = std::min(lo, v);
                                          hi = std::max(hi, v);
                                      }
                              ranges[i] = {lo, hi};
                          }
                      });
    // Background (lo > hi) marks "not stored".
    auto tree = std::make_shared<RangeTree>(openvdb::Vec2f(1.f, -1.f));
    auto acc = openvdb::tree::ValueAccessor<RangeTree>(*tree);
    for (std::size_t i = 0; i < regions.size(); ++i) acc.setValue(regions[i], ranges[i]);
    mTree = tree;
    mStored = regions.size();

    if (box.empty()) {
        mBox = openvdb::BBoxd();  // nothing can hide anything
    } else {
        mBox = openvdb::BBoxd(box.min().asVec3d() - openvdb::Vec3d(kRegion),
                              box.max().asVec3d() + openvdb::Vec3d(kRegion));
    }
}

openvdb::Vec2f RegionRanges::range(const openvdb::Coord& r,
                                   openvdb::FloatGrid::ConstAccessor& acc) const {
    const openvdb::Vec2f stored = mTree->getValue(r);
    return stored[0] <= stored[1] ? stored : cornerRange(r, acc);
}

Occluder::Occluder(const openvdb::FloatGrid& grid, const RegionRanges& ranges, double iso,
                   Polarity polarity, const OcclusionOptions& options)
    : mGrid(&grid),
      mRanges(&ranges),
      mAcc(grid.getConstAccessor()),
      mIso(float(iso)),
      mSign(polarity == Polarity::Density ? 1.f : -1.f),
      mOptions(options) {}

Occluder::Occluder(const Occluder& o)
    : mGrid(o.mGrid),
      mRanges(o.mRanges),
      mAcc(o.mGrid->getConstAccessor()),
      mIso(o.mIso),
      mSign(o.mSign),
      mOptions(o.mOptions) {}

bool Occluder::hidden(const openvdb::Vec3d& pWorld, const openvdb::Vec3d& eyeWorld) {
    const openvdb::BBoxd& box = mRanges->marchBox();
    if (box.empty()) return false;
    const openvdb::Vec3d p = mGrid->worldToIndex(pWorld);
    openvdb::Vec3d d = mGrid->worldToIndex(eyeWorld) - p;
    const double length = d.length();
    if (!(length > mOptions.bias)) return false;
    d /= length;
    // The part of the segment inside the march box (slab test).
    double t0 = mOptions.bias, t1 = length;
    for (int a = 0; a < 3; ++a) {
        if (d[a] == 0.0) {
            if (p[a] < box.min()[a] || p[a] > box.max()[a]) return false;
            continue;
        }
        double ta = (box.min()[a] - p[a]) / d[a], tb = (box.max()[a] - p[a]) / d[a];
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
    }
    if (t0 >= t1) return false;

    // 3D DDA over regions; regions whose range holds the iso-value are marched.
    const openvdb::Vec3d start = p + t0 * d;
    openvdb::Coord r(int(std::floor(start[0] / kRegion)), int(std::floor(start[1] / kRegion)),
                     int(std::floor(start[2] / kRegion)));
    openvdb::Vec3d tMax, tDelta;
    openvdb::Coord stepDir;
    for (int a = 0; a < 3; ++a) {
        if (d[a] > 0.0) {
            stepDir[a] = 1;
            tMax[a] = ((r[a] + 1) * double(kRegion) - p[a]) / d[a];
            tDelta[a] = kRegion / d[a];
        } else if (d[a] < 0.0) {
            stepDir[a] = -1;
            tMax[a] = (r[a] * double(kRegion) - p[a]) / d[a];
            tDelta[a] = -kRegion / d[a];
        } else {
            stepDir[a] = 0;
            tMax[a] = tDelta[a] = std::numeric_limits<double>::infinity();
        }
    }
    double t = t0, sample = t0;
    while (t < t1) {
        const double tExit = std::min({tMax[0], tMax[1], tMax[2], t1});
        const openvdb::Vec2f range = mRanges->range(r, mAcc);
        if (inside(range[0]) && inside(range[1])) return true;
        if (range[0] <= mIso && mIso <= range[1]) {
            for (sample = std::max(sample, t); sample < tExit; sample += mOptions.step) {
                const openvdb::Vec3d x = p + sample * d;
                if (inside(openvdb::tools::BoxSampler::sample(mAcc, x))) return true;
            }
        }
        t = tExit;
        const int a = tMax[0] <= tMax[1] && tMax[0] <= tMax[2] ? 0 : (tMax[1] <= tMax[2] ? 1 : 2);
        r[a] += stepDir[a];
        tMax[a] += tDelta[a];
    }
    return false;
}

}  // namespace vdbhatch
