/// @file StatisticsHierarchy.h
/// @brief Per-region statistics of a volume at 2x2x2, 4x4x4, ... cells (the paper's octree,
/// section 3.2), stored as sparse OpenVDB grids with 8-bit conservative quantization, so
/// seeding for any iso-value skips regions that cannot hold the iso-surface.
#pragma once

#include <openvdb/openvdb.h>
#include <vdbhatch/Volume.h>
#include <vdbhatch/geometry/Kernel.h>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace vdbhatch {

/// Maps a value range onto 0..255 so that rounding is conservative: lower bounds round down,
/// upper bounds round up, and every decoded bound is within one step of the true one.
struct Quantizer {
    double lo = 0.0, step = 1.0;

    Quantizer() = default;
    Quantizer(double lo, double hi);
    std::uint8_t down(double v) const;  ///< largest q with decode(q) <= v
    std::uint8_t up(double v) const;    ///< smallest q with decode(q) >= v
    /// down and up of @a n values at once, the same bytes: the quotients in a loop the
    /// compiler vectorizes, then the guards against their rounding one by one.
    void down(const double* v, std::uint8_t* out, std::size_t n) const;
    void up(const double* v, std::uint8_t* out, std::size_t n) const;
    double decode(std::uint8_t q) const { return lo + step * q; }
};

/// One region's statistics, decoded (bounds are conservative, see Quantizer).
struct RegionStats {
    double minValue = 0.0, maxValue = 0.0;
    double maxGradient = 0.0;       ///< largest |gradient| at the region's voxels (world units)
    double maxMeanCurvature = 0.0;  ///< largest |mean curvature| there (1 / world length)

    bool mayContain(double iso) const { return minValue <= iso && iso <= maxValue; }
};

/// Level l >= 1 holds one voxel per region of 2^l x 2^l x 2^l cells, at region coordinate r:
/// the cells from r 2^l to (r+1) 2^l - 1, whose corners are the input voxels r 2^l ..
/// (r+1) 2^l inclusive. Each value packs four bytes: min value, max value, max gradient,
/// max mean curvature. Only regions that hold active input voxels are active; the top level
/// has a single region when the data spans one.
class StatisticsHierarchy {
public:
    /// Small nodes (leaves of 4^3 regions under 8^3 internal nodes): region grids are coarse
    /// and sparse, and OpenVDB's default 32^3 and 16^3 internal nodes would dominate memory.
    using PackedTree = openvdb::tree::Tree3<std::uint32_t, 3, 2>::Type;
    using PackedGrid = openvdb::Grid<PackedTree>;

    /// How the first level is merged from the input leaves. The value bounds' quantizer is
    /// known before the derivatives (the values are read as the level is laid out), so they
    /// always merge as bytes straight into the level. The magnitudes' are known only after:
    /// in one pass, accumulators keep each region's largest gradient and curvature exact
    /// until then (512 bytes per hierarchy leaf: on foot at 512^3, about a third of the
    /// grid's memory); in two, the first finds those ranges so that the second merges their
    /// bytes too (twice the derivatives' time, no accumulators). Quantizing is monotone, so
    /// the smallest of the rounded-down minima is the rounded-down smallest minimum (and
    /// alike for the maxima): the levels are the same, byte for byte.
    enum class Passes {
        ByLimit,  ///< one, unless a memory limit leaves room for two passes only
        One,
        Two
    };

    /// Builds every level in parallel over the active leaves (magnitudes with @a kernel:
    /// forEachLeafMagnitudes).
    /// With @a memoryLimit (bytes, 0: none), once the first level's layout is known, takes the
    /// passes it leaves room for (passesFor), or refuses (an input Error, exit 3, as running
    /// out of memory is); the levels are the same either way.
    static StatisticsHierarchy build(const Volume& volume, const KernelSpec& kernel,
                                     std::size_t memoryLimit = 0, Passes passes = Passes::ByLimit);

    /// Bytes a build takes beyond the first level's layout, at most, for @a leaves hierarchy
    /// leaves in it: the merge accumulators (one pass only), the coarser levels, and a
    /// reserve for each thread's scratch and the allocator.
    static std::size_t buildBytes(std::size_t leaves, Passes passes = Passes::One);

    /// The passes a build of @a leaves hierarchy leaves takes under @a memoryLimit (0: none)
    /// while the process holds @a held bytes: one where its buildBytes fit, else two where
    /// theirs do; refused (memoryLimitError) where neither fits.
    static Passes passesFor(std::size_t memoryLimit, std::size_t held, std::size_t leaves);
    /// The passes this hierarchy was built in (One or Two), and how many that is.
    Passes passes() const { return mPasses; }
    int passCount() const { return mPasses == Passes::Two ? 2 : 1; }

    int levelCount() const { return static_cast<int>(mLevels.size()); }
    /// Level @a l, 1 <= l <= levelCount().
    const PackedGrid& level(int l) const { return *mLevels[static_cast<size_t>(l - 1)]; }
    RegionStats decode(std::uint32_t packed) const;
    /// The statistics of region @a r at level @a l; false when the region is empty.
    bool region(int l, const openvdb::Coord& r, RegionStats& out) const;
    /// The same, packed (decode gives the statistics): a twelfth of their size, for lists.
    bool packedRegion(int l, const openvdb::Coord& r, std::uint32_t& out) const;

    const Quantizer& valueQuantizer() const { return mValue; }
    const Quantizer& gradientQuantizer() const { return mGradient; }
    const Quantizer& curvatureQuantizer() const { return mCurvature; }
    /// Bytes held by the level grids (tree nodes and buffers).
    std::size_t memoryBytes() const;

    static std::uint32_t pack(std::uint8_t lo, std::uint8_t hi, std::uint8_t g, std::uint8_t k) {
        return std::uint32_t(lo) | std::uint32_t(hi) << 8 | std::uint32_t(g) << 16 |
               std::uint32_t(k) << 24;
    }
    /// Packed union of two regions: smaller min, larger maxima.
    static std::uint32_t merge(std::uint32_t a, std::uint32_t b);

private:
    std::vector<PackedGrid::Ptr> mLevels;
    Quantizer mValue, mGradient, mCurvature;
    Passes mPasses = Passes::One;
};

}  // namespace vdbhatch
