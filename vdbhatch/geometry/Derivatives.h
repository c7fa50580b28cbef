/// @file Derivatives.h
/// @brief Value, gradient and Hessian of a float grid reconstructed with a chosen kernel, at
/// any world-space point or in bulk at the active voxels; all in world units.
#pragma once

#include <openvdb/openvdb.h>
#include <vdbhatch/geometry/Kernel.h>

#include <functional>
#include <memory>

namespace vdbhatch {

/// The local second-order picture of the field at one point, in world units.
struct Derivatives {
    double value = 0.0;
    openvdb::Vec3d gradient{0.0};
    openvdb::math::Mat3d hessian = openvdb::math::Mat3d::zero();  ///< symmetric
};

/// The third derivatives as well, for what follows the change of curvature along the surface
/// (ridge and valley lines); only the point sampler computes them.
struct Derivatives3 : Derivatives {
    double third[3][3][3] = {};  ///< f_ijk, symmetric in its indices

    /// The third derivative along @a a: sum of f_ijk a_i a_j a_k.
    double along(const openvdb::Vec3d& a) const;
};

/// The grid's index-to-world map as an affine matrix, so samples need no virtual calls.
/// Any linear OpenVDB transform (scale, anisotropic scale, rotation) is handled.
class LinearMap {
public:
    explicit LinearMap(const openvdb::math::Transform& transform);
    openvdb::Vec3d worldToIndex(const openvdb::Vec3d& p) const { return mInv * (p - mOrigin); }
    openvdb::Vec3d indexToWorld(const openvdb::Vec3d& ijk) const { return mJac * ijk + mOrigin; }
    /// Turns index-space derivatives into world-space ones (g_w = J^-T g, H_w = J^-T H J^-1).
    void toWorld(Derivatives& d) const;
    void toWorld(Derivatives3& d) const;
    /// The smallest voxel edge, in world units.
    double minVoxelSize() const { return mMinVoxel; }
    /// True for scale (and translate) maps, where toWorld is a per-axis scaling.
    bool isDiagonal() const { return mDiagonal; }
    /// J^-1, world to index (toWorld's g_w = J^-T g, H_w = J^-T H J^-1 for bulk passes that
    /// apply it themselves).
    const openvdb::math::Mat3d& inverse() const { return mInv; }

private:
    openvdb::math::Mat3d mJac, mInv, mInvT;
    openvdb::Vec3d mOrigin;
    openvdb::Vec3d mInvScale;  ///< 1 / voxel size per axis, for diagonal maps
    double mMinVoxel;
    bool mDiagonal;
};

/// Reconstructs derivatives at arbitrary points. Holds an accessor, so each thread makes its
/// own copy (copies start with a fresh accessor); the grid must outlive the sampler.
class DerivativeSampler {
public:
    DerivativeSampler(const openvdb::FloatGrid& grid, const KernelSpec& kernel);
    DerivativeSampler(const DerivativeSampler& other);
    DerivativeSampler& operator=(const DerivativeSampler&) = delete;

    Derivatives atWorld(const openvdb::Vec3d& p);
    /// @a ijk is a continuous index-space position (voxel centres at integers).
    Derivatives atIndex(const openvdb::Vec3d& ijk);
    /// With third derivatives (a plain loop over the taps: several times the cost of atWorld).
    Derivatives3 thirdAtWorld(const openvdb::Vec3d& p);

    const KernelSpec& kernel() const { return mKernel; }
    const LinearMap& map() const { return mMap; }
    const openvdb::FloatGrid& grid() const { return *mGrid; }

private:
    const openvdb::FloatGrid* mGrid;
    KernelSpec mKernel;
    LinearMap mMap;
    openvdb::FloatGrid::ConstAccessor mAccessor;
};

using FloatLeaf = openvdb::FloatGrid::TreeType::LeafNodeType;

struct LeafPass;

/// Derivatives at the 512 voxel centres of any 8^3 block of the grid (a leaf, part of a tile,
/// or outside the tree) by separable passes: what forEachLeafDerivatives does per leaf, for
/// callers that pick their blocks themselves. Holds an accessor and scratch: one per thread.
class BlockDerivatives {
public:
    BlockDerivatives(const openvdb::FloatGrid& grid, const KernelSpec& kernel);
    BlockDerivatives(const BlockDerivatives& other);
    BlockDerivatives& operator=(const BlockDerivatives&) = delete;
    ~BlockDerivatives();

    /// Fills @a out[x * 64 + y * 8 + z] (a leaf's linear offset) for the block whose lowest
    /// voxel is @a origin (a multiple of 8 on every axis).
    void compute(const openvdb::Coord& origin, Derivatives* out);
    /// The reconstructed values alone, in the same order: three one-weight passes instead of
    /// the ten outputs of compute().
    void computeValues(const openvdb::Coord& origin, float* out);

private:
    const openvdb::FloatGrid* mGrid;
    KernelSpec mKernel;
    LinearMap mMap;
    openvdb::FloatGrid::ConstAccessor mAccessor;
    std::unique_ptr<LeafPass> mPass;
};

/// Calls @a visit for every leaf of the grid with the derivatives at its 512 voxels
/// (indexed by the leaf's linear offset; inactive voxels are filled too). Leaves are
/// processed in parallel with TBB when @a threaded, so @a visit must be safe to call
/// concurrently for different leaves.
void forEachLeafDerivatives(const openvdb::FloatGrid& grid, const KernelSpec& kernel,
                            const std::function<void(const FloatLeaf&, const Derivatives*)>& visit,
                            bool threaded = true);

/// The kernel's reconstructed value at every voxel of @a grid's leaves (tiles kept as they
/// are): a grid whose trilinear iso-surface is, to a small fraction of a voxel, the one the
/// kernel sees, so ray marching and meshing follow the surface strokes were traced on (a
/// Gaussian moves a noisy CT surface by up to a voxel from the raw one).
openvdb::FloatGrid::Ptr reconstructedGrid(const openvdb::FloatGrid& grid, const KernelSpec& kernel);
/// The memory reconstructedGrid takes beside @a grid, a copy of its tree: what a caller under
/// a memory limit checks first (checkRoomFor), as the copy of a large scan's grid alone can
/// pass it.
std::size_t reconstructedGridBytes(const openvdb::FloatGrid& grid);

/// Which of a grid's leaves the reconstructed surface at an iso-value keeps: a leaf is left
/// out only where its reconstructed values, and those of the voxels around it, all lie on one
/// side of the iso-value (bounded from the samples within the kernel's reach of them and the
/// kernel's weights, negative ones included). A third to a half of the upsampled foot scans'
/// leaves (RESULTS "Scale"); nearly all of a level set's narrow band.
struct SurfaceBand {
    /// Per leaf, in tree order: NaN where it is kept, else the value of the inactive tile that
    /// takes its place, on the side of the iso-value its reconstructed values lie.
    std::vector<float> tiles;
    std::size_t kept = 0;
    /// The leaves trimToSurfaceReach took from the grid, by origin, and their tiles' values:
    /// tiles of the reconstructed surface as the others not kept.
    std::vector<std::pair<openvdb::Coord, float>> trimmed;
};
SurfaceBand surfaceBand(const openvdb::FloatGrid& grid, const KernelSpec& kernel, double iso);
/// A band from each leaf's whole range instead of its facing layers: every leaf surfaceBand
/// keeps and maybe more, each other with a tile value on the side its reconstructed values lie
/// (a looser bound), in a fraction of the time. What trimToTracingReach needs, which dilates
/// it anyway. Where the leaves fill less than a quarter of their box, surfaceBand's.
SurfaceBand leafRangeBand(const openvdb::FloatGrid& grid, const KernelSpec& kernel, double iso);
/// The memory reconstructedSurface takes for @a band, about.
std::size_t reconstructedSurfaceBytes(const SurfaceBand& band);
/// The kernel's reconstructed surface where it can be: the leaves @a band keeps, as
/// reconstructedGrid computes them, and a tile for every other (those trimToSurfaceReach
/// took included). A cell of voxels that meets the surface has its eight corners in leaves
/// kept, and every other cell's corners lie on one side: what ray marching (with the march box
/// taken from @a grid before any trim, marchExtent) and meshing at the band's iso-value find
/// on it is what they find on reconstructedGrid's copy, at the band's memory (issue 15).
openvdb::FloatGrid::Ptr reconstructedSurface(const openvdb::FloatGrid& grid,
                                             const KernelSpec& kernel, const SurfaceBand& band);

/// Lets go of the leaves of @a grid that nothing on the reconstructed surface of @a band
/// reads: those beyond the kernel's reach (between voxels, so derivatives at the surface's
/// points too) of every leaf the band keeps, each replaced by an inactive tile of its band
/// value. reconstructedSurface of the trimmed grid and the band returned is the surface of the
/// whole grid, node for node, and derivatives anywhere on it read the values they did: the
/// grid is then good for that surface only (a drawing's). @a band is surfaceBand's of @a grid
/// for @a kernel; a usage error otherwise.
SurfaceBand trimToSurfaceReach(openvdb::FloatGrid& grid, const KernelSpec& kernel,
                               SurfaceBand band);

/// Lets go of the leaves of @a grid that tracing on the surface of @a band cannot read, for
/// hatching a scan whose surface reaches a share of its leaves. Tracing computes the blocks
/// that hold a corner of a cell its samples reach, in the leaves the band keeps and those next
/// to them (measured on the scans of ../shared/data), and their derivatives read the kernel's
/// reach beyond: the leaves within those two reaches stay, and so do those on the faces of
/// the active voxels' box, so that the box and which of its faces the surface crosses are what
/// they were. The others become inactive tiles of their band values, as trimToSurfaceReach's,
/// and the strokes traced are the same bytes. The volume's fingerprint and its active voxel
/// count change: take them before. @a band is surfaceBand's or leafRangeBand's of @a grid for
/// @a kernel; a usage
/// error otherwise.
SurfaceBand trimToTracingReach(openvdb::FloatGrid& grid, const KernelSpec& kernel,
                               SurfaceBand band);

}  // namespace vdbhatch
