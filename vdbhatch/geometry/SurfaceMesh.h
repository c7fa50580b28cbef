/// @file SurfaceMesh.h
/// @brief The iso-surface as a triangle mesh (OpenVDB's volumeToMesh over the grid's leaves),
/// and the zero sets of functions on it, chained into curves: what occluding contours and
/// ridge and valley lines are found on (after Burns et al. 2005, "Line drawings from volume
/// data", and Ohtake et al. 2004). The curves are resolution-independent: a vector drawing or
/// a stroke file holds them as they are.
#pragma once

#include <openvdb/openvdb.h>
#include <vdbhatch/geometry/Curvature.h>

#include <array>
#include <cstdint>
#include <functional>
#include <unordered_map>
#include <vector>

namespace vdbhatch {

struct SurfaceMesh {
    std::vector<openvdb::Vec3s> points;     ///< world space
    std::vector<openvdb::Vec3I> triangles;  ///< quads split along the diagonal from corner 0
};

/// The mesh of @a surface's iso-surface at @a iso over its leaves. Active tiles are meshed as
/// inactive (volumeToMesh would mesh their faces voxel by voxel: a root tile's six faces are
/// 10^8 quads; issue 18, row 7); where a leaf meets a tile the leaf's side is meshed as before,
/// so the work follows the leaves.
SurfaceMesh meshIsoSurface(const openvdb::FloatGrid& surface, double iso);

/// About how many triangles meshIsoSurface(@a surface, @a iso) gives, without meshing: two
/// (one quad) per grid edge from a leaf voxel to its +x, +y or +z neighbour that the
/// iso-surface crosses, counted in parallel over the leaves whose values reach across @a iso.
/// The whole surface's count of what MeshRegions checks a memory budget against per region.
std::size_t estimateMeshTriangles(const openvdb::FloatGrid& surface, double iso);

/// The grid edges from a voxel of @a leaf to its +x, +y or +z neighbour (read through @a acc
/// past the leaf) that the iso-surface at @a iso crosses: estimateMeshTriangles' count, per
/// leaf.
std::size_t crossedEdges(const openvdb::FloatTree::LeafNodeType& leaf,
                         const openvdb::FloatGrid::ConstAccessor& acc, double iso);

/// Bytes a contour pass holds per mesh triangle at its peak, about: the mesh, volumeToMesh's
/// scratch, the per-point curvature and the zero set's edges (measured with foot at 512^3:
/// 270 MiB for 5.8M triangles; docs/SCALE.md), with room to spare. The feature lines' region
/// pass holds about 8 more (k1, its change and e1 at a point, 20 bytes where the contours
/// keep 4, and about two triangles a point), within the spare.
constexpr std::size_t kContourBytesPerTriangle = 64;

/// Calls @a visit(i, curvature, derivatives) for every point i of @a mesh with the principal
/// curvatures there (under @a options, which callers take once from the grid) and the
/// derivatives they came from, third ones included when @a third (one sample either way:
/// thirdAtWorld costs 1.6 plain samples with gauss:1, two cost 2.6), in parallel: @a visit writes
/// only what belongs to i.
void forEachPointCurvature(
    const SurfaceMesh& mesh, const DerivativeSampler& prototype, Polarity polarity,
    const CurvatureOptions& options, bool third,
    const std::function<void(std::size_t, const CurvatureSample&, const Derivatives3&)>& visit);

/// The derivative along unit @a t (projected into the triangle's plane) of the function that
/// is linear on the triangle (@a xa, @a xb, @a xc) with values @a fa, @a fb, @a fc there; 0
/// for a degenerate triangle. Tells a zero set's rising side from its falling one.
double derivativeOnTriangle(const openvdb::Vec3d& xa, const openvdb::Vec3d& xb,
                            const openvdb::Vec3d& xc, double fa, double fb, double fc,
                            const openvdb::Vec3d& t);

/// One curve on the mesh: world points with the unit normals there.
struct MeshCurve {
    std::vector<openvdb::Vec3d> points;
    std::vector<openvdb::Vec3f> normals;
    bool closed = false;  ///< the last point joins the first
};

/// The length of @a curve, its closing segment included when it is closed.
double curveLength(const MeshCurve& curve);

/// One curve of chained segments, as the indices of its points.
struct SegmentChain {
    std::vector<std::uint32_t> points;
    bool closed = false;  ///< the last point joins the first
};

/// Segments (pairs of indices of @a pointCount points) chained at shared points: open chains
/// from their free ends first, then the loops, each in the order its first segment comes. A
/// point where three or more segments meet (a non-manifold edge) ends a chain there.
std::vector<SegmentChain> chainSegmentIndices(
    std::size_t pointCount, const std::vector<std::array<std::uint32_t, 2>>& segments);

/// @a chain's points and their unit normals, from @a points and @a normals.
MeshCurve curveOf(const SegmentChain& chain, const std::vector<openvdb::Vec3d>& points,
                  const std::vector<openvdb::Vec3f>& normals);

/// The segments chained into curves (chainSegmentIndices, curveOf).
std::vector<MeshCurve> chainSegments(const std::vector<openvdb::Vec3d>& points,
                                     const std::vector<openvdb::Vec3f>& normals,
                                     const std::vector<std::array<std::uint32_t, 2>>& segments);

/// Where the linear interpolant of values on a triangle's corners changes sign: on the two
/// edges from the corner odd out (@a odd) to @a u and @a v, with the values there.
struct TriangleCrossing {
    std::uint32_t odd, u, v;
    float go, gu, gv;
};

/// The crossing of triangle (@a a, @a b, @a c) with values @a ga, @a gb, @a gc at its
/// corners; false where no edge changes sign or a value is not finite.
bool crossTriangle(std::uint32_t a, std::uint32_t b, std::uint32_t c, float ga, float gb, float gc,
                   TriangleCrossing& out);

/// Where the linear interpolant of @a ga at @a xa and @a gb at @a xb vanishes on that edge
/// (@a ga and @a gb of opposite signs), with the unit normals @a na and @a nb interpolated
/// there (@a na where they cancel). The caller orders the ends, so that every triangle that
/// asks gets the same point.
void zeroOnEdge(const openvdb::Vec3s& xa, const openvdb::Vec3s& xb, const openvdb::Vec3f& na,
                const openvdb::Vec3f& nb, float ga, float gb, openvdb::Vec3d& point,
                openvdb::Vec3f& normal);

/// The zero set of a function that is linear on each triangle, built triangle by triangle
/// and chained across shared edges. Values are given per triangle corner, so a function
/// whose sign depends on a per-vertex orientation (ridges: the sign of e1) can be given
/// aligned per triangle; two triangles that share an edge must give its two ends values in
/// the same ratio, so they agree on where it crosses. Deterministic: the result depends only
/// on the order triangles are added in.
class MeshZeroSet {
public:
    /// @a normals: a unit normal per mesh point, interpolated at the crossings. Both are held
    /// by reference and must outlive the zero set.
    MeshZeroSet(const SurfaceMesh& mesh, const std::vector<openvdb::Vec3f>& normals);

    /// Adds the segment where the linear interpolant of @a ga, @a gb, @a gc (the values at
    /// corners @a a, @a b, @a c) vanishes; nothing where no edge changes sign or a value is
    /// not finite.
    void addTriangle(std::uint32_t a, std::uint32_t b, std::uint32_t c, float ga, float gb,
                     float gc);

    std::size_t segmentCount() const { return mSegments.size(); }

    /// The segments chained into curves (chainSegments), in the order they were added.
    std::vector<MeshCurve> curves() const {
        return chainSegments(mPoints, mPointNormals, mSegments);
    }

private:
    std::uint32_t crossing(std::uint32_t a, std::uint32_t b, float ga, float gb);

    const SurfaceMesh& mMesh;
    const std::vector<openvdb::Vec3f>& mNormals;
    std::vector<openvdb::Vec3d> mPoints;
    std::vector<openvdb::Vec3f> mPointNormals;
    std::unordered_map<std::uint64_t, std::uint32_t> mPointOfEdge;
    std::vector<std::array<std::uint32_t, 2>> mSegments;  ///< point indices
};

}  // namespace vdbhatch
