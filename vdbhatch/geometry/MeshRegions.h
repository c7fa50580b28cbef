/// @file MeshRegions.h
/// @brief The iso-surface's mesh one region at a time, and the zero set of a function on it
/// chained across regions: what a drawing's contours are found on without holding the whole
/// mesh (issue 15: at 2048^3 that mesh alone is about 8.8 GB).
#pragma once

#include <openvdb/openvdb.h>
#include <vdbhatch/geometry/SurfaceMesh.h>
#include <vdbhatch/util/Ranks.h>

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace vdbhatch {

/// The mesh meshIsoSurface gives, cut into cubic regions of 2^log2 voxels a side (index
/// space). Region i is meshed on its own (OpenVDB's volumeToMesh over a copy of the leaves and
/// tiles in and one leaf around it), and keeps the faces whose centroid lies in it. A face's
/// points lie in the cells around its grid edge and depend only on those cells' corners, so
/// every region that meshes a face gives it the same points, bit for bit, and every face of
/// the whole mesh is kept by exactly one region.
class MeshRegions {
public:
    /// 256 voxels: 32^3 leaves. Smaller regions hold less at once and repeat more of their
    /// neighbours (a leaf around each); foot at 1024^3 drew its contours in 17 s with these, 24
    /// s with 128-voxel regions and 19 s with the whole mesh at once.
    static constexpr int kDefaultLog2 = 8;
    /// Regions are a leaf (3) to 4096 voxels (12) a side; other sizes are taken to the nearer.
    /// A region's estimate visits every leaf position in it and around it, within the surface.
    static constexpr int kLargestLog2 = 12;

    /// The regions of @a surface (held by reference) that can hold a face at @a iso: those
    /// with a leaf, and their neighbours (a face between two regions may centre on either).
    MeshRegions(const openvdb::FloatGrid& surface, double iso, int log2Edge = kDefaultLog2);

    std::size_t size() const { return mRegions.size(); }

    /// Region @a i's faces, as triangles, with only the points they use.
    SurfaceMesh mesh(std::size_t i) const;

    /// About how many triangles region @a i's meshing holds at once: estimateMeshTriangles'
    /// count over the region with its leaf around. What a memory budget checks.
    std::size_t estimatedTriangles(std::size_t i) const { return mTriangles[i]; }
    /// The most of those.
    std::size_t largestTriangles() const;

private:
    std::vector<std::size_t> estimateTriangles() const;

    const openvdb::FloatGrid& mSurface;
    double mIso;
    int mLog2;
    std::vector<openvdb::Coord> mRegions;  ///< region coordinates, sorted
    std::vector<std::size_t> mTriangles;   ///< estimatedTriangles, per region
    /// The surface's leaves' bounding box, empty where it has active tiles: a region whose
    /// copy would hold it all is meshed without the copy.
    openvdb::CoordBBox mLeafBox;
    /// The leaves' and the non-background tiles' bounding box: no region looks past it.
    openvdb::CoordBBox mNodes;
};

/// A mesh point known by its position's bits: the same point in every region that meshes it.
using PointKey = std::array<std::uint32_t, 3>;

/// The zero set of a function linear on each triangle, over meshes given one region at a time
/// (MeshRegions), as MeshZeroSet finds it on one mesh. A crossing is known by its edge's two
/// point keys, so segments from different regions meet where they share an edge. A loop that
/// closes inside its region is done when the region is; the rest of a region's segments wait
/// for the regions they continue into. takeCurves() depends only on the set of segments: not on
/// the regions, their order, the threads or the ranks that found them.
class RegionZeroSet {
public:
    /// Which curves to keep: a drawing drops those too short to see, and most loops of a
    /// noisy scan's contours close within a region, so they go as soon as it is done. All
    /// are kept without.
    using Keep = std::function<bool(const MeshCurve&)>;

    explicit RegionZeroSet(Keep keep = {}) : mKeep(std::move(keep)) {}

    /// Adds, to the region being added, the segment where the linear interpolant of @a ga,
    /// @a gb, @a gc (the values at corners @a a, @a b, @a c of @a mesh, whose unit normals are
    /// @a normals) vanishes; nothing where no edge changes sign or a value is not finite.
    void addTriangle(const SurfaceMesh& mesh, const std::vector<openvdb::Vec3f>& normals,
                     std::uint32_t a, std::uint32_t b, std::uint32_t c, float ga, float gb,
                     float gc);

    /// Ends the region being added: its loops are done, its other segments wait.
    void finishRegion();

    /// Segments added, in every region.
    std::size_t segmentCount() const { return mSegmentCount; }

    /// About the most bytes takeCurves() takes beside what the zero set holds: the waiting
    /// segments chained.
    std::size_t curvesBytes() const;

    /// Every rank's curves and waiting segments on every rank. Collective.
    void gather(Ranks& ranks);

    /// The loops kept and the waiting segments chained (chainSegmentIndices), each curve from
    /// its least point key (a loop towards the lesser of that point's neighbours, an open
    /// chain from its lesser end), in the order of those keys. Moved out: the set is left
    /// empty.
    std::vector<MeshCurve> takeCurves();

private:
    using EdgeKey = std::array<PointKey, 2>;
    struct Crossing {
        EdgeKey edge;  ///< its edge's point keys, the lesser first
        openvdb::Vec3d point;
        openvdb::Vec3f normal;
    };
    struct Segment {
        std::array<Crossing, 2> ends;
    };
    /// A curve from its least key, with its first two points' keys to sort it by.
    struct KeyedCurve {
        EdgeKey first, second;
        MeshCurve curve;
    };
    static Crossing crossing(const SurfaceMesh& mesh, const std::vector<openvdb::Vec3f>& normals,
                             std::uint32_t a, std::uint32_t b, float ga, float gb);
    /// @a segments chained. With @a waiting, only the loops come out and the open chains'
    /// segments go there; without, every chain comes out.
    std::vector<KeyedCurve> chain(const std::vector<Segment>& segments,
                                  std::vector<Segment>* waiting) const;

    Keep mKeep;
    std::vector<Segment> mRegion, mWaiting;
    std::vector<KeyedCurve> mDone;
    std::size_t mSegmentCount = 0;
};

/// What zeroSetByRegion counted on every rank.
struct ZeroSetCounts {
    std::size_t meshFaces = 0, segments = 0;  ///< faces: triangles
};

/// What zeroSetByRegion found: the curves kept, and the counts.
struct RegionCurves {
    std::vector<MeshCurve> curves;
    ZeroSetCounts counts;
};

/// Adds a region's triangles to the zero set: the function's values at its mesh's points.
using AddRegion = std::function<void(const SurfaceMesh& mesh, RegionZeroSet& zeros)>;
/// The same for several zero sets found on each region's mesh together (ridges and valleys):
/// adds to zeros[k] for set k.
using AddRegionToSets =
    std::function<void(const SurfaceMesh& mesh, std::vector<RegionZeroSet>& zeros)>;

/// The zero set @a addRegion finds on @a regions' meshes, one region at a time, chained into
/// the curves @a keep accepts (RegionZeroSet). Each rank takes a contiguous share of the
/// regions and all gather the rest (collective when @a ranks is given). Under @a memoryLimit
/// (bytes, 0: none) it is refused for @a what (checkRoomFor, exit 3) before the largest
/// region's mesh, before each region's beside what the zero set holds by then, and before the
/// curves are chained.
RegionCurves zeroSetByRegion(const MeshRegions& regions, RegionZeroSet::Keep keep,
                             const AddRegion& addRegion, Ranks* ranks, std::size_t memoryLimit,
                             const std::string& what);

/// zeroSetByRegion for one zero set per entry of @a keeps, each region meshed once for all:
/// set k's curves, those keeps[k] accepts, are entry k. Each set is refused on its own before
/// it is chained, beside the sets chained before it.
std::vector<RegionCurves> zeroSetsByRegion(const MeshRegions& regions,
                                           std::vector<RegionZeroSet::Keep> keeps,
                                           const AddRegionToSets& addRegion, Ranks* ranks,
                                           std::size_t memoryLimit, const std::string& what);

}  // namespace vdbhatch
