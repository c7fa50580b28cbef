/// @file CurvatureField.h
/// @brief The principal-direction field the stroke tracer walks: at any world point, the
/// field value and gradient (to stay on the surface) and e1 or e2 (to move along it), with
/// the sign chosen to agree with a reference direction. Two ways to get it: ExactField
/// reconstructs derivatives at every point with the kernel; CachedField computes them once per
/// touched 8^3 block, in bulk, and interpolates trilinearly as the paper does (section 4.2).
#pragma once

#include <vdbhatch/geometry/Curvature.h>
#include <vdbhatch/geometry/Derivatives.h>

#include <array>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <cstring>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <shared_mutex>
#include <unordered_map>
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

/// @a x where @a first, else @a y, chosen by bits rather than a branch: where the choice has
/// no pattern from one call to the next (which branch of a cross, which sign), the coherence
/// sweeps spent their time mispredicting it.
inline double selectBits(bool first, double x, double y) {
    const std::uint64_t keep = std::uint64_t(0) - std::uint64_t(first);
    std::uint64_t u, v;
    std::memcpy(&u, &x, sizeof u);
    std::memcpy(&v, &y, sizeof v);
    const std::uint64_t r = (u & keep) | (v & ~keep);
    double out;
    std::memcpy(&out, &r, sizeof out);
    return out;
}
inline openvdb::Vec3d selectBits(bool first, const openvdb::Vec3d& x, const openvdb::Vec3d& y) {
    return {selectBits(first, x[0], y[0]), selectBits(first, x[1], y[1]),
            selectBits(first, x[2], y[2])};
}
/// -v where @a negate, else v, without a branch (a negation flips the sign bits: the same
/// values as `negate ? -v : v`).
inline openvdb::Vec3d negatedIf(bool negate, const openvdb::Vec3d& v) {
    return selectBits(negate, -v, v);
}

/// Of the four directions of a cross (@a d and n x d, and their opposites; @a d tangent to
/// the unit normal @a n), the one closest to @a reference.
/// Inline: the coherence pass calls it for every pair of neighbouring cells in every sweep.
inline openvdb::Vec3d matchCross(const openvdb::Vec3d& d, const openvdb::Vec3d& n,
                                 const openvdb::Vec3d& reference) {
    const openvdb::Vec3d q = n.cross(d);
    const double a = d.dot(reference), b = q.dot(reference);
    const bool first = std::abs(a) >= std::abs(b);
    return negatedIf(selectBits(first, a, b) < 0.0, selectBits(first, d, q));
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
/// thread (deterministic: a block's content does not depend on who computes it, nor on what
/// was evicted before). Shared by every CachedField of one tracing run. With a byte limit the
/// cache holds at most that many bytes of blocks and evicts the least recently used one
/// (CLOCK) that no thread holds, so that output is the same for any limit (issue 15).
///
/// With a band (keepBand) a block keeps only the voxels near the iso-surface, those strokes
/// read: 41% (torus) to 60% (foot) of a band block's in RESULTS "Scale" (docs/SCALE.md). A sample
/// that reads past them gets the block again in full, so every sample is the same as with every
/// voxel kept.
class FieldCache {
public:
    struct Entry {
        float value;
        float gradient[3];
        float e1[3];
        float k1, k2;
        std::uint32_t flags;
    };
    /// A block as computed, every voxel in a leaf's linear order.
    using Block = std::array<Entry, 512>;
    /// Entries are stored in pages of this many, so that blocks of any size share one pool.
    static constexpr int kPageEntries = 64;

    /// A block as stored: the voxels kept (a bit per voxel) and their entries, in order.
    struct Stored {
        std::uint64_t kept[8] = {};
        std::uint16_t before[8] = {};  ///< entries kept in the words before each
        std::uint16_t count = 0;
        Entry* pages[512 / kPageEntries] = {};

        bool complete() const { return count == 512; }
        /// Whether voxel @a i (x * 64 + y * 8 + z) was kept.
        bool keeps(int i) const { return (kept[i >> 6] >> (i & 63)) & 1; }
        /// The entry of voxel @a i (x * 64 + y * 8 + z), or null where it was not kept.
        const Entry* find(int i) const {
            const std::uint64_t word = kept[i >> 6], bit = std::uint64_t(1) << (i & 63);
            if (!(word & bit)) return nullptr;
            const int rank = before[i >> 6] + __builtin_popcountll(word & (bit - 1));
            return pages[rank / kPageEntries] + rank % kPageEntries;
        }
        /// The @a rank-th entry kept.
        Entry& at(int rank) const { return pages[rank / kPageEntries][rank % kPageEntries]; }
    };

    /// What computing a block takes, one per thread.
    struct Workspace {
        Workspace(const Volume& volume, const KernelSpec& kernel);
        Workspace(const Workspace& other);
        BlockDerivatives derivatives;
        std::vector<Derivatives> values;
        std::unique_ptr<Block> block;  ///< the block in full, before it is stored
    };

private:
    struct Slot;

public:
    /// A block held resident: what acquire gives and release takes back.
    struct Held {
        const Stored* block = nullptr;
        Slot* slot = nullptr;
    };
    /// Rewrites a freshly computed block in place (the coherence pass's directions).
    using Rewrite = std::function<void(const openvdb::Coord& origin, Block& block)>;

    /// The least a limit leaves the blocks: one arena chunk, room for 16 threads' held blocks.
    static constexpr std::size_t kMinimumBytes = std::size_t(4) << 20;

    /// @a byteLimit bounds the blocks' memory (whole 4 MiB chunks); 0 leaves it unbounded.
    FieldCache(const Volume& volume, const KernelSpec& kernel, const CurvatureOptions& options,
               std::size_t byteLimit = 0);
    ~FieldCache();
    FieldCache(const FieldCache&) = delete;
    FieldCache& operator=(const FieldCache&) = delete;

    /// The block whose lowest voxel is @a origin, computing it with @a work if needed; with
    /// @a complete, every voxel of it. It stays resident until released.
    Held acquire(const openvdb::Coord& origin, Workspace& work, bool complete = false);
    void release(const Held& held);

    /// Blocks computed from now on keep only the voxels within @a halfWidth world units of
    /// the iso-surface @a iso, estimated as |value - iso| / |gradient|, the gradient taken
    /// at least a quarter of the block's largest (where it nearly vanishes the estimate says
    /// little). A voxel the coherence pass counts as band (within a narrower width) is always
    /// kept. Ignored by a reusable cache, whose blocks serve any iso-value. Not thread-safe:
    /// no block may be held; blocks kept for another band are dropped.
    void keepBand(double iso, double halfWidth);

    /// Sets the rewrite every block gets once computed, and applies it now to the resident
    /// blocks (in parallel). While one is set the cache is coherent: the directions form a
    /// cross field, e1 stands for the hatch direction and n x e1 for the cross-hatch, and
    /// samples match neighbouring directions up to quarter turns instead of up to sign.
    /// Not thread-safe: no block may be held.
    void setRewrite(Rewrite rewrite);
    bool coherent() const { return static_cast<bool>(mRewrite); }

    /// A reusable cache keeps what a rewrite overwrites, so that restore() can give back the
    /// principal directions for another iso-value or light: the blocks depend on neither,
    /// and the viewer keeps one cache across re-traces.
    void setReusable(bool reusable) { mReusable = reusable; }
    bool reusable() const { return mReusable; }
    /// The principal directions back in every rewritten block, and no rewrite.
    void restore();

    /// Blocks computed so far, recomputations after eviction included.
    std::size_t blockCount() const { return mComputed; }
    /// Blocks evicted so far.
    std::size_t evictions() const { return mEvicted; }
    /// Blocks computed again in full because a sample read past their band.
    std::size_t completions() const { return mCompleted; }
    /// Memory the blocks took at most (whole arena chunks).
    std::size_t bytes() const;
    /// Memory the resident blocks' entries take now (whole pages).
    std::size_t entryBytes() const;
    /// A new limit (0: none), for a cache kept across traces: past it blocks are evicted
    /// instead of added; memory already taken stays with the cache. Not thread-safe.
    void setByteLimit(std::size_t byteLimit);
    /// The byte limit, rounded down to whole chunks but at least one chunk (0: none).
    std::size_t byteLimit() const { return mByteLimit; }
    const Volume& volume() const { return mVolume; }
    const KernelSpec& kernel() const { return mKernel; }
    Polarity polarity() const { return mVolume.polarity; }

private:
    struct Original {
        float e1[3];
        std::uint32_t flags;
    };
    // Pins and the reference bit change under the shared lock (a hit) or none (a release);
    // the rest only under the exclusive one.
    struct Slot {
        Stored block;
        openvdb::Coord origin;
        std::atomic<int> pins{0};               ///< holders; a held block is never evicted
        std::atomic<bool> referenced{false};    ///< used since the clock hand last passed
        bool ready = false;                     ///< computed (else free, or being computed)
        bool replaced = false;                  ///< by its block in full; freed once let go
        std::unique_ptr<Original[]> originals;  ///< a reusable cache's directions before rewrite
    };
    struct CoordHash {
        std::size_t operator()(const openvdb::Coord& c) const {
            // Origins are multiples of 8: hash the block index, or the low bits stay zero.
            return std::size_t(c[0] >> 3) * 73856093u ^ std::size_t(c[1] >> 3) * 19349663u ^
                   std::size_t(c[2] >> 3) * 83492791u;
        }
    };

    /// The block at @a origin into @a work's, and which of its voxels to keep into @a chosen
    /// (all with @a complete); the voxels left out have no principal curvatures.
    void compute(const openvdb::Coord& origin, Workspace& work, bool complete,
                 Stored& chosen) const;
    /// Which voxels of a block (value and gradient known) to keep, into @a stored's mask
    /// and counts.
    void choose(const Block& block, bool complete, Stored& stored) const;
    void rewrite(Slot& slot, Block& full);
    std::uint32_t takeSlot();  ///< with mMutex held
    /// Pages for @a slot's entries, evicting others past the limit; with mMutex held.
    void allocatePages(Slot& slot);
    void freeSlot(std::uint32_t id);  ///< its pages back to the pool; with mMutex held
    bool evictOne();                  ///< CLOCK; false where every block is held
    void freeReplaced();              ///< replaced slots no thread holds; with mMutex held

    const Volume& mVolume;
    KernelSpec mKernel;
    CurvatureOptions mOptions;
    std::size_t mByteLimit = 0;
    bool mBand = false;
    double mBandIso = 0.0, mBandHalfWidth = 0.0;
    // Shared for hits, so that threads finding their blocks do not wait on each other.
    std::shared_mutex mMutex;
    std::condition_variable_any mFilled;
    std::unordered_map<openvdb::Coord, std::uint32_t, CoordHash> mIndex;
    std::deque<Slot> mSlots;  // a deque: slots stay where they are while it grows
    std::vector<std::uint32_t> mFree, mReplaced;
    std::size_t mHand = 0, mComputed = 0, mEvicted = 0, mCompleted = 0;
    // Pages are carved from large chunks that may be backed by huge pages: page faults, not
    // arithmetic, dominated block creation when each block was its own allocation.
    std::vector<void*> mChunks;
    std::size_t mChunkUsed = 0, mPagesInUse = 0;
    std::vector<Entry*> mFreePages;
    bool mReusable = false;
    Rewrite mRewrite;
};

/// Trilinear interpolation of a FieldCache. Directions are aligned to the reference before
/// they are averaged (e1 has no sign), and voxels without a direction (umbilic, flat) do not
/// vote; where they hold most of the weight the sample has no direction either. One per thread.
class CachedField {
public:
    explicit CachedField(FieldCache& cache);
    CachedField(const CachedField& other);
    CachedField& operator=(const CachedField&) = delete;
    ~CachedField() { releaseMemo(); }

    void sample(const openvdb::Vec3d& p, Principal which, const openvdb::Vec3d& reference,
                FieldSample& out);
    const LinearMap& map() const { return mMap; }

private:
    /// The resident block at @a origin (held in the memo), in full with @a complete.
    const FieldCache::Stored& block(const openvdb::Coord& origin, bool complete = false);
    void releaseMemo();

    FieldCache* mCache;
    LinearMap mMap;
    double mSide;  ///< +1: normal along the gradient (level sets), -1 (density)
    FieldCache::Workspace mWork;
    // A small direct-mapped memo of recently used blocks, held resident, so most lookups
    // skip the cache's lock.
    static constexpr int kMemo = 16;
    openvdb::Coord mMemoKey[kMemo];
    FieldCache::Held mMemo[kMemo] = {};
};

}  // namespace vdbhatch
