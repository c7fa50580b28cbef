#include <sys/mman.h>
#include <tbb/parallel_for.h>
#include <vdbhatch/trace/CurvatureField.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <new>

namespace vdbhatch {

using openvdb::Coord;
using openvdb::Vec3d;

ExactField::ExactField(const Volume& volume, const KernelSpec& kernel,
                       const CurvatureOptions& options)
    : mSampler(*volume.grid, kernel), mPolarity(volume.polarity), mOptions(options) {}

void ExactField::sample(const Vec3d& p, Principal which, const Vec3d& reference, FieldSample& out) {
    const Derivatives d = mSampler.atWorld(p);
    const CurvatureSample c = principalCurvatures(d, mPolarity, mOptions);
    out.value = d.value;
    out.gradient = d.gradient;
    out.normal = c.normal;
    out.flags = c.flags;
    const bool major = which == Principal::Major;
    out.direction = major ? c.e1 : c.e2;
    out.curvature = major ? c.k1 : c.k2;
    out.anisotropy = std::abs(c.k1 - c.k2);
    out.largest = std::abs(c.k1);
    if (out.direction.dot(reference) < 0.0) out.direction = -out.direction;
}

namespace {
constexpr std::size_t kChunkBytes = std::size_t(4) << 20;
constexpr std::size_t kHugePage = std::size_t(2) << 20;
constexpr std::size_t kBlocksPerChunk = kChunkBytes / sizeof(FieldCache::Block);
}  // namespace

FieldCache::FieldCache(const Volume& volume, const KernelSpec& kernel,
                       const CurvatureOptions& options, std::size_t byteLimit)
    : mVolume(volume), mKernel(kernel), mOptions(options) {
    setByteLimit(byteLimit);
}

void FieldCache::setByteLimit(std::size_t byteLimit) {
    // Whole chunks, and at least one: a block never straddles two.
    const std::size_t chunks = std::max<std::size_t>(byteLimit / kChunkBytes, 1);
    mMaxBlocks = byteLimit > 0 ? chunks * kBlocksPerChunk : 0;
    mByteLimit = byteLimit > 0 ? chunks * kChunkBytes : 0;
}

FieldCache::~FieldCache() {
    for (void* c : mChunks) std::free(c);
}

std::size_t FieldCache::bytes() const { return mChunks.size() * kChunkBytes; }

FieldCache::Block* FieldCache::allocateBlock() {
    if (mChunks.empty() || mChunkUsed + sizeof(Block) > kChunkBytes) {
        void* chunk = std::aligned_alloc(kHugePage, kChunkBytes);
        if (!chunk) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
        madvise(chunk, kChunkBytes, MADV_HUGEPAGE);  // a hint; fine if refused
#endif
        mChunks.push_back(chunk);
        mChunkUsed = 0;
    }
    void* at = static_cast<char*>(mChunks.back()) + mChunkUsed;
    mChunkUsed += sizeof(Block);
    return new (at) Block;  // Entry is trivial: nothing to destroy later
}

std::uint32_t FieldCache::takeSlot() {
    const auto fresh = [&]() {
        mSlots.emplace_back().block = allocateBlock();
        return static_cast<std::uint32_t>(mSlots.size() - 1);
    };
    if (!mFree.empty()) {
        const std::uint32_t id = mFree.back();
        mFree.pop_back();
        return id;
    }
    if (mMaxBlocks == 0 || mSlots.size() < mMaxBlocks) return fresh();
    // CLOCK: a block used since the hand last passed gets another round.
    for (std::size_t step = 0; step < 2 * mSlots.size(); ++step) {
        const std::size_t id = mHand;
        Slot& s = mSlots[id];
        mHand = (mHand + 1) % mSlots.size();
        if (!s.ready || s.pins.load() > 0) continue;
        if (s.referenced.exchange(false, std::memory_order_relaxed)) continue;
        mIndex.erase(s.origin);
        s.ready = false;
        s.originals.reset();
        ++mEvicted;
        return static_cast<std::uint32_t>(id);
    }
    // Every block is held (more threads than the limit has room for): exceed it rather
    // than wait for a block that may be held by this very thread.
    return fresh();
}

void FieldCache::compute(const Coord& origin, Block& block, BlockDerivatives& scratch,
                         std::vector<Derivatives>& derivatives) const {
    derivatives.resize(512);
    scratch.compute(origin, derivatives.data());
    for (int i = 0; i < 512; ++i) {
        const Derivatives& d = derivatives[std::size_t(i)];
        const CurvatureSample c = principalCurvatures(d, mVolume.polarity, mOptions);
        Entry& e = block[std::size_t(i)];
        e.value = static_cast<float>(d.value);
        for (int a = 0; a < 3; ++a) {
            e.gradient[a] = static_cast<float>(d.gradient[a]);
            e.e1[a] = static_cast<float>(c.e1[a]);
        }
        e.k1 = static_cast<float>(c.k1);
        e.k2 = static_cast<float>(c.k2);
        e.flags = c.flags;
        // Float storage can overflow where double did not (values near 1e38).
        if (!std::isfinite(e.value) ||
            !std::isfinite(e.gradient[0] + e.gradient[1] + e.gradient[2]) ||
            !std::isfinite(e.k1 + e.k2 + e.e1[0] + e.e1[1] + e.e1[2])) {
            e = Entry{0.f, {0.f, 0.f, 0.f}, {1.f, 0.f, 0.f}, 0.f, 0.f, kNonFinite | kNoGradient};
        }
    }
}

void FieldCache::rewrite(Slot& slot) {
    if (mReusable) {
        slot.originals.reset(new Original[512]);
        for (std::size_t i = 0; i < 512; ++i) {
            const Entry& e = (*slot.block)[i];
            slot.originals[i] = {{e.e1[0], e.e1[1], e.e1[2]}, e.flags};
        }
    }
    mRewrite(slot.origin, *slot.block);
}

FieldCache::Held FieldCache::acquire(const Coord& origin, BlockDerivatives& scratch,
                                     std::vector<Derivatives>& derivatives) {
    {
        std::shared_lock<std::shared_mutex> lock(mMutex);
        const auto it = mIndex.find(origin);
        if (it != mIndex.end()) {
            Slot& s = mSlots[it->second];
            if (s.ready) {
                s.pins.fetch_add(1);
                s.referenced.store(true, std::memory_order_relaxed);
                return {s.block, &s};
            }
        }
    }
    std::unique_lock<std::shared_mutex> lock(mMutex);
    for (auto it = mIndex.find(origin); it != mIndex.end(); it = mIndex.find(origin)) {
        Slot& s = mSlots[it->second];
        if (s.ready) {
            s.pins.fetch_add(1);
            s.referenced.store(true, std::memory_order_relaxed);
            return {s.block, &s};
        }
        mFilled.wait(lock);  // another thread is computing it
    }
    const std::uint32_t id = takeSlot();
    Slot& s = mSlots[id];
    s.origin = origin;
    s.pins.store(1);
    s.referenced.store(true, std::memory_order_relaxed);
    mIndex.emplace(origin, id);
    lock.unlock();
    try {
        compute(origin, *s.block, scratch, derivatives);
        if (mRewrite) rewrite(s);
    } catch (...) {
        lock.lock();
        mIndex.erase(origin);  // no half-made block for the next thread to find
        s.pins.store(0);
        mFree.push_back(id);
        mFilled.notify_all();
        throw;
    }
    lock.lock();
    s.ready = true;
    ++mComputed;
    mFilled.notify_all();
    return {s.block, &s};
}

void FieldCache::release(const Held& held) {
    if (held.slot) held.slot->pins.fetch_sub(1);
}

void FieldCache::setRewrite(Rewrite rewrite) {
    mRewrite = std::move(rewrite);
    tbb::parallel_for(std::size_t(0), mSlots.size(), [&](std::size_t i) {
        if (mSlots[i].ready) this->rewrite(mSlots[i]);
    });
}

void FieldCache::restore() {
    for (Slot& s : mSlots) {
        if (!s.originals) continue;
        for (std::size_t i = 0; i < 512; ++i) {
            Entry& e = (*s.block)[i];
            std::copy(s.originals[i].e1, s.originals[i].e1 + 3, e.e1);
            e.flags = s.originals[i].flags;
        }
        s.originals.reset();
    }
    mRewrite = nullptr;
}

CachedField::CachedField(FieldCache& cache)
    : mCache(&cache),
      mMap(cache.volume().grid->transform()),
      mSide(cache.polarity() == Polarity::LevelSet ? 1.0 : -1.0),
      mScratch(*cache.volume().grid, cache.kernel()) {}

CachedField::CachedField(const CachedField& other) : CachedField(*other.mCache) {}

void CachedField::releaseMemo() {
    for (FieldCache::Held& h : mMemo) {
        mCache->release(h);
        h = {};
    }
}

const FieldCache::Entry& CachedField::entry(const Coord& ijk) {
    const Coord origin(ijk[0] & ~7, ijk[1] & ~7, ijk[2] & ~7);
    const int slot = ((origin[0] >> 3) * 5 + (origin[1] >> 3) * 3 + (origin[2] >> 3)) & (kMemo - 1);
    if (mMemo[slot].block == nullptr || mMemoKey[slot] != origin) {
        // Acquire before release: on a small cache the block let go could be the one asked.
        const FieldCache::Held held = mCache->acquire(origin, mScratch, mDerivatives);
        mCache->release(mMemo[slot]);
        mMemo[slot] = held;
        mMemoKey[slot] = origin;
    }
    return (*mMemo[slot].block)[((ijk[0] & 7) << 6) | ((ijk[1] & 7) << 3) | (ijk[2] & 7)];
}

void CachedField::sample(const Vec3d& p, Principal which, const Vec3d& reference,
                         FieldSample& out) {
    const Vec3d x = mMap.worldToIndex(p);
    if (!(std::abs(x[0]) < 1e9 && std::abs(x[1]) < 1e9 && std::abs(x[2]) < 1e9)) {
        out.flags = kNoGradient | kNonFinite;
        return;
    }
    const Coord base(static_cast<int>(std::floor(x[0])), static_cast<int>(std::floor(x[1])),
                     static_cast<int>(std::floor(x[2])));
    const Vec3d f = x - base.asVec3d();
    // The eight corners, from one block when the cell does not straddle two.
    const FieldCache::Entry* c[8];
    if ((base[0] & 7) != 7 && (base[1] & 7) != 7 && (base[2] & 7) != 7) {
        const FieldCache::Entry* first = &entry(base);
        static constexpr int kOffset[8] = {0, 1, 8, 9, 64, 65, 72, 73};
        for (int i = 0; i < 8; ++i) c[i] = first + kOffset[i];
    } else {
        for (int i = 0; i < 8; ++i) c[i] = &entry(base.offsetBy(i >> 2, (i >> 1) & 1, i & 1));
    }
    double w[8];
    for (int i = 0; i < 8; ++i) {
        w[i] = ((i >> 2) ? f[0] : 1.0 - f[0]) * (((i >> 1) & 1) ? f[1] : 1.0 - f[1]) *
               ((i & 1) ? f[2] : 1.0 - f[2]);
    }
    // One pass: value and gradient from every finite voxel (one without a normal still has
    // both), curvature from those with a normal, e1 from those with a direction, each signed
    // to agree with the reference. For e2 = n x e1 the e1 reference is ref x n, since
    // (n x e1).ref = e1.(ref x n).
    const bool major = which == Principal::Major;
    // A coherent field matches corners up to quarter turns, so a reference is already in the
    // frame of the direction asked for; without one, e1 (the hatch) is the frame.
    const bool coherent = mCache->coherent();
    const bool seedFrame = reference.lengthSqr() == 0.0;
    Vec3d ref = reference;
    if (!major && !seedFrame && !coherent) {
        Vec3d g(0.0);
        for (int i = 0; i < 8; ++i)
            g += w[i] * Vec3d(c[i]->gradient[0], c[i]->gradient[1], c[i]->gradient[2]);
        ref = ref.cross(mSide * g);
    }
    double value = 0.0, curvature = 0.0, gap = 0.0, largest = 0.0, curvatureWeight = 0.0,
           weight = 0.0;
    Vec3d gradient(0.0), direction(0.0);
    for (int i = 0; i < 8; ++i) {
        const FieldCache::Entry& e = *c[i];
        if (e.flags & kNonFinite) {
            if (w[i] > 0.0) {
                out.flags = e.flags;
                return;
            }
            continue;
        }
        value += w[i] * e.value;
        gradient += w[i] * Vec3d(e.gradient[0], e.gradient[1], e.gradient[2]);
        if (e.flags & kNoGradient) continue;
        curvature += w[i] * (major ? e.k1 : e.k2);
        gap += w[i] * std::abs(e.k1 - e.k2);
        largest += w[i] * std::abs(e.k1);
        curvatureWeight += w[i];
        if (e.flags & (kUmbilic | kFlat)) continue;
        const Vec3d d(e.e1[0], e.e1[1], e.e1[2]);
        if (ref.lengthSqr() == 0.0) ref = d;  // no reference: agree with the first voxel
        if (coherent) {
            // By hand: Vec3d::normalize leaves vectors under 1e-7 as they are, and a
            // gradient can be that small (values scaled by 1e-30 are still a surface).
            Vec3d n(e.gradient[0], e.gradient[1], e.gradient[2]);
            n /= n.length();
            direction += w[i] * matchCross(d, n, ref);
        } else {
            direction += (d.dot(ref) < 0.0 ? -w[i] : w[i]) * d;
        }
        weight += w[i];
    }
    out.value = value;
    out.gradient = gradient;
    const double gl = gradient.length();
    if (!(gl > 0.0) || !std::isfinite(gl)) {
        out.flags = kNoGradient;
        return;
    }
    out.normal = (mSide / gl) * gradient;
    out.curvature = curvatureWeight > 0.0 ? curvature / curvatureWeight : 0.0;
    out.anisotropy = curvatureWeight > 0.0 ? gap / curvatureWeight : 0.0;
    out.largest = curvatureWeight > 0.0 ? largest / curvatureWeight : 0.0;
    direction -= out.normal * direction.dot(out.normal);
    const double dl = direction.length();
    // Most of the weight on voxels without a direction: none here either.
    if (weight < 0.5 || !(dl > 1e-6 * weight)) {
        out.flags = kUmbilic;
        return;
    }
    out.flags = 0;
    const bool inFrame = major || (coherent && !seedFrame);
    out.direction = inFrame ? direction / dl : out.normal.cross(direction / dl);
}

}  // namespace vdbhatch
