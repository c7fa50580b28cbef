/// @file CurvatureField.h
/// @brief The principal-direction field the stroke tracer walks: at any world point, the
/// field value and gradient (to stay on the surface) and e1 or e2 (to move along it), with
/// the sign chosen to agree with a reference direction. Two ways to get it: ExactField
/// reconstructs derivatives at every point with the kernel; CachedField computes them once per
/// touched 8^3 block, in bulk, and interpolates trilinearly as the paper does (section 4.2).
#pragma once

#include <tbb/concurrent_hash_map.h>
#include <vdbhatch/geometry/Curvature.h>
#include <vdbhatch/geometry/Derivatives.h>

#include <array>
#include <atomic>
#include <cmath>
#include <memory>
#include <mutex>
#include <vector>

namespace vdbhatch {

/// Which principal direction a stroke follows: e1 for hatches, e2 for cross-hatches.
enum class Principal { Major, Minor };

/// The field at one point.
struct FieldSample {
    double value = 0.0;
    openvdb::Vec3d gradient{0.0};       ///< world units
    openvdb::Vec3d normal{0, 0, 1};     ///< unit, out of the object
    openvdb::Vec3d direction{1, 0, 0};  ///< unit tangent along e1 or e2, signed by the reference
    double curvature = 0.0;             ///< normal curvature along the direction (k1 or k2)
    double anisotropy = 0.0;            ///< |k1 - k2|: how well the directions are defined
    double largest = 0.0;               ///< |k1|, the larger principal curvature's magnitude
    std::uint32_t flags = 0;            ///< CurvatureFlag bits

    /// No normal (kNoGradient, kNonFinite): the surface is lost here.
    bool lost() const { return (flags & (kNoGradient | kNonFinite)) != 0; }
    /// A direction to follow exists (none of the flags is set).
    bool hasDirection() const { return flags == 0; }
};

/// Of the four directions of a cross (@a d and n x d, and their opposites; @a d tangent to
/// the unit normal @a n), the one closest to @a reference.
/// Inline: the coherence pass calls it for every pair of neighbouring cells in every sweep.
inline openvdb::Vec3d matchCross(const openvdb::Vec3d& d, const openvdb::Vec3d& n,
                                 const openvdb::Vec3d& reference) {
    const openvdb::Vec3d q = n.cross(d);
    const double a = d.dot(reference), b = q.dot(reference);
    if (std::abs(a) >= std::abs(b)) return a < 0.0 ? -d : d;
    return b < 0.0 ? -q : q;
}

/// Derivatives by the kernel at every sample: the most accurate, the most expensive.
class ExactField {
public:
    ExactField(const Volume& volume, const KernelSpec& kernel, const CurvatureOptions& options);

    /// Samples at world point @a p; the direction's sign agrees with @a reference (any sign
    /// when it is zero).
    void sample(const openvdb::Vec3d& p, Principal which, const openvdb::Vec3d& reference,
                FieldSample& out);
    const LinearMap& map() const { return mSampler.map(); }

private:
    DerivativeSampler mSampler;
    Polarity mPolarity;
    CurvatureOptions mOptions;
};

/// Per-voxel field values for the 8^3 blocks strokes visit, computed on first use by any
/// thread (deterministic: a block's content does not depend on who computes it). Shared by
/// every CachedField of one tracing run.
class FieldCache {
public:
    struct Entry {
        float value;
        float gradient[3];
        float e1[3];
        float k1, k2;
        std::uint32_t flags;
    };
    using Block = std::array<Entry, 512>;

    FieldCache(const Volume& volume, const KernelSpec& kernel, const CurvatureOptions& options);

    /// The block whose lowest voxel is @a origin, computing it with @a scratch if needed.
    const Block& block(const openvdb::Coord& origin, BlockDerivatives& scratch,
                       std::vector<Derivatives>& derivatives);

    ~FieldCache();
    FieldCache(const FieldCache&) = delete;
    FieldCache& operator=(const FieldCache&) = delete;

    /// The block whose lowest voxel is @a origin if it was computed, else null: the coherence
    /// pass (DirectionField.h) rewrites directions in place before tracing starts.
    Block* find(const openvdb::Coord& origin);

    /// After the coherence pass the directions form a cross field: e1 stands for the hatch
    /// direction and n x e1 for the cross-hatch, and samples match neighbouring directions up
    /// to quarter turns instead of up to sign.
    void setCoherent(bool coherent) { mCoherent = coherent; }
    bool coherent() const { return mCoherent; }

    /// A reusable cache keeps what the coherence pass overwrites, so that restore() can give
    /// back the principal directions for another iso-value or light: the blocks depend on
    /// neither, and the viewer keeps one cache across re-traces.
    struct Original {
        Entry* entry;
        float e1[3];
        std::uint32_t flags;
    };
    void setReusable(bool reusable) { mReusable = reusable; }
    bool reusable() const { return mReusable; }
    /// Room for @a count more originals, to be filled before the entries are rewritten; null
    /// unless reusable. Not thread-safe; the slots may be filled from any thread.
    Original* keepOriginals(std::size_t count);
    /// The principal directions back where the coherence pass rewrote them; not coherent.
    void restore();

    std::size_t blockCount() const { return mBlocks.size(); }
    /// Memory the blocks took (whole arena chunks).
    std::size_t bytes() const;
    const Volume& volume() const { return mVolume; }
    const KernelSpec& kernel() const { return mKernel; }
    Polarity polarity() const { return mVolume.polarity; }

private:
    struct CoordHash {
        static std::size_t hash(const openvdb::Coord& c) {
            // Origins are multiples of 8: hash the block index, or the low bits stay zero.
            return std::size_t(c[0] >> 3) * 73856093u ^ std::size_t(c[1] >> 3) * 19349663u ^
                   std::size_t(c[2] >> 3) * 83492791u;
        }
        static bool equal(const openvdb::Coord& a, const openvdb::Coord& b) { return a == b; }
    };

    Block* allocateBlock();

    const Volume& mVolume;
    KernelSpec mKernel;
    CurvatureOptions mOptions;
    tbb::concurrent_hash_map<openvdb::Coord, Block*, CoordHash> mBlocks;
    // Blocks are carved from large chunks that may be backed by huge pages: page faults, not
    // arithmetic, dominated block creation when each block was its own allocation.
    std::mutex mArenaMutex;
    std::vector<void*> mChunks;
    std::size_t mChunkUsed = 0;
    bool mCoherent = false, mReusable = false;
    std::vector<Original> mOriginals;
};

/// Trilinear interpolation of a FieldCache. Directions are aligned to the reference before
/// they are averaged (e1 has no sign), and voxels without a direction (umbilic, flat) do not
/// vote; where they hold most of the weight the sample has no direction either. One per thread.
class CachedField {
public:
    explicit CachedField(FieldCache& cache);
    CachedField(const CachedField& other);
    CachedField& operator=(const CachedField&) = delete;

    void sample(const openvdb::Vec3d& p, Principal which, const openvdb::Vec3d& reference,
                FieldSample& out);
    const LinearMap& map() const { return mMap; }

private:
    const FieldCache::Entry& entry(const openvdb::Coord& ijk);

    FieldCache* mCache;
    LinearMap mMap;
    double mSide;  ///< +1: normal along the gradient (level sets), -1 (density)
    BlockDerivatives mScratch;
    std::vector<Derivatives> mDerivatives;
    // A small direct-mapped memo of recently used blocks, so most lookups skip the hash map.
    static constexpr int kMemo = 16;
    openvdb::Coord mMemoKey[kMemo];
    const FieldCache::Block* mMemo[kMemo] = {};
};

}  // namespace vdbhatch
