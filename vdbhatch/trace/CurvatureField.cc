#include <sys/mman.h>
#include <tbb/enumerable_thread_specific.h>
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
constexpr std::size_t kPageBytes = FieldCache::kPageEntries * sizeof(FieldCache::Entry);
/// A slot and its index entry (an unordered_map node and its bucket), about.
constexpr std::size_t kSlotBytes = 256;
/// What a voxel left out of a block reads as, where a whole block is needed: no gradient,
/// so no pass counts it.
constexpr FieldCache::Entry kLeftOut{0.f, {0.f, 0.f, 0.f}, {1.f, 0.f, 0.f}, 0.f, 0.f, kNoGradient};
/// A voxel whose float entry overflowed.
constexpr FieldCache::Entry kNotFinite{0.f, {0.f, 0.f, 0.f},         {1.f, 0.f, 0.f}, 0.f,
                                       0.f, kNonFinite | kNoGradient};

int pagesFor(int entries) {
    return (entries + FieldCache::kPageEntries - 1) / FieldCache::kPageEntries;
}
}  // namespace

FieldCache::Workspace::Workspace(const Volume& volume, const KernelSpec& kernel)
    : derivatives(*volume.grid, kernel), block(new Block) {}

FieldCache::Workspace::Workspace(const Workspace& other)
    : derivatives(other.derivatives), block(new Block) {}

FieldCache::FieldCache(const Volume& volume, const KernelSpec& kernel,
                       const CurvatureOptions& options, std::size_t byteLimit)
    : mVolume(volume), mKernel(kernel), mOptions(options) {
    setByteLimit(byteLimit);
}

void FieldCache::setByteLimit(std::size_t byteLimit) {
    // Whole chunks, and at least one.
    const std::size_t chunks = std::max<std::size_t>(byteLimit / kChunkBytes, 1);
    mByteLimit = byteLimit > 0 ? chunks * kChunkBytes : 0;
}

FieldCache::~FieldCache() {
    for (void* c : mChunks) std::free(c);
}

std::size_t FieldCache::bytes() const { return mChunks.size() * kChunkBytes; }

std::size_t FieldCache::entryBytes() const { return mPagesInUse * kPageBytes; }

void FieldCache::keepBand(double iso, double halfWidth) {
    if (mReusable) return;
    if (mBand && iso == mBandIso && halfWidth == mBandHalfWidth) return;
    // Blocks kept for another band may lack voxels this one counts on.
    for (std::size_t id = 0; id < mSlots.size(); ++id) {
        Slot& s = mSlots[id];
        if (s.ready && !s.replaced && !s.block.complete()) {  // replaced: freed by freeReplaced
            mIndex.erase(s.origin);
            freeSlot(std::uint32_t(id));
            ++mEvicted;
        }
    }
    mBand = true;
    mBandIso = iso;
    mBandHalfWidth = halfWidth;
}

void FieldCache::freeSlot(std::uint32_t id) {
    Slot& s = mSlots[id];
    for (Entry* page : s.block.pages) {
        if (!page) continue;  // pages are taken one by one: an allocation may have failed
        mFreePages.push_back(page);
        --mPagesInUse;
    }
    s.block = Stored{};
    s.ready = false;
    s.replaced = false;
    s.originals.reset();
    mFree.push_back(id);
}

bool FieldCache::evictOne() {
    // CLOCK: a block used since the hand last passed gets another round.
    for (std::size_t step = 0; step < 2 * mSlots.size(); ++step) {
        const std::size_t id = mHand;
        Slot& s = mSlots[id];
        mHand = (mHand + 1) % mSlots.size();
        if (!s.ready || s.replaced || s.pins.load() > 0) continue;
        if (s.referenced.exchange(false, std::memory_order_relaxed)) continue;
        mIndex.erase(s.origin);
        freeSlot(std::uint32_t(id));
        ++mEvicted;
        return true;
    }
    return false;
}

void FieldCache::freeReplaced() {
    std::size_t kept = 0;
    for (std::uint32_t id : mReplaced) {
        if (mSlots[id].pins.load() > 0)
            mReplaced[kept++] = id;
        else
            freeSlot(id);
    }
    mReplaced.resize(kept);
}

void FieldCache::allocatePages(Slot& slot) {
    static_assert(sizeof(Slot) + 64 <= kSlotBytes, "the limit counts every slot's bytes");
    const int needed = pagesFor(slot.block.count);
    freeReplaced();
    // Past the limit, evict; where every block is held (more threads than the limit has
    // room for), exceed it rather than wait for a block that may be held by this very thread.
    // The limit counts the slots too, each with its index entry: a slot is a tenth of a
    // one-page block, and uncounted they took foot at 1024^3 21 MiB past a 3630M limit.
    const auto over = [&] {
        return mByteLimit > 0 &&
               (mPagesInUse + std::size_t(needed)) * kPageBytes + mSlots.size() * kSlotBytes >
                   mByteLimit;
    };
    while (over() && evictOne()) {
    }
    for (int p = 0; p < needed; ++p) {
        if (mFreePages.empty()) {
            if (mChunks.empty() || mChunkUsed + kPageBytes > kChunkBytes) {
                void* chunk = std::aligned_alloc(kHugePage, kChunkBytes);
                if (!chunk) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
                madvise(chunk, kChunkBytes, MADV_HUGEPAGE);  // a hint; fine if refused
#endif
                mChunks.push_back(chunk);
                mChunkUsed = 0;
            }
            // Entry is trivial: nothing to construct or destroy.
            mFreePages.push_back(
                reinterpret_cast<Entry*>(static_cast<char*>(mChunks.back()) + mChunkUsed));
            mChunkUsed += kPageBytes;
        }
        slot.block.pages[p] = mFreePages.back();
        mFreePages.pop_back();
        ++mPagesInUse;
    }
}

std::uint32_t FieldCache::takeSlot() {
    if (!mFree.empty()) {
        const std::uint32_t id = mFree.back();
        mFree.pop_back();
        return id;
    }
    mSlots.emplace_back();
    return static_cast<std::uint32_t>(mSlots.size() - 1);
}

void FieldCache::compute(const Coord& origin, Workspace& work, bool complete,
                         Stored& chosen) const {
    work.values.resize(512);
    work.derivatives.compute(origin, work.values.data());
    Block& block = *work.block;
    // Value and gradient first: they decide which voxels the block keeps, and only those
    // need their principal curvatures. The others read as kLeftOut does meanwhile.
    for (int i = 0; i < 512; ++i) {
        const Derivatives& d = work.values[std::size_t(i)];
        Entry& e = block[std::size_t(i)];
        e = kLeftOut;
        e.value = static_cast<float>(d.value);
        for (int a = 0; a < 3; ++a) e.gradient[a] = static_cast<float>(d.gradient[a]);
        // Float storage can overflow where double did not (values near 1e38).
        if (!std::isfinite(e.value) ||
            !std::isfinite(e.gradient[0] + e.gradient[1] + e.gradient[2]))
            e = kNotFinite;
    }
    choose(block, complete, chosen);
    for (int i = 0; i < 512; ++i) {
        Entry& e = block[std::size_t(i)];
        if (!chosen.keeps(i) || (e.flags & kNonFinite)) continue;
        const CurvatureSample c =
            principalCurvatures(work.values[std::size_t(i)], mVolume.polarity, mOptions);
        for (int a = 0; a < 3; ++a) e.e1[a] = static_cast<float>(c.e1[a]);
        e.k1 = static_cast<float>(c.k1);
        e.k2 = static_cast<float>(c.k2);
        e.flags = c.flags;
        if (!std::isfinite(e.k1 + e.k2 + e.e1[0] + e.e1[1] + e.e1[2])) e = kNotFinite;
    }
}

void FieldCache::choose(const Block& block, bool complete, Stored& stored) const {
    const auto length = [](const Entry& e) {
        return Vec3d(e.gradient[0], e.gradient[1], e.gradient[2]).length();
    };
    double floor = 0.0;
    if (mBand && !complete) {
        for (const Entry& e : block) floor = std::max(floor, length(e));
        floor *= 0.25;
    }
    int count = 0;
    for (int w = 0; w < 8; ++w) {
        std::uint64_t word = 0;
        for (int b = 0; b < 64; ++b) {
            const Entry& e = block[std::size_t(w * 64 + b)];
            // The same test as the coherence pass's band (|value - iso| against a multiple
            // of |gradient|), with a width at least its own and a gradient at least the
            // voxel's: a band voxel is always kept.
            const bool keep =
                !mBand || complete ||
                std::abs(e.value - mBandIso) <= mBandHalfWidth * std::max(length(e), floor);
            word |= std::uint64_t(keep) << b;
        }
        stored.kept[w] = word;
        stored.before[w] = std::uint16_t(count);
        count += __builtin_popcountll(word);
    }
    stored.count = std::uint16_t(count);
}

void FieldCache::rewrite(Slot& slot, Block& full) {
    if (mReusable) {
        slot.originals.reset(new Original[slot.block.count]);
        std::size_t rank = 0;
        for (int i = 0; i < 512; ++i) {
            if (!slot.block.keeps(i)) continue;
            const Entry& e = full[std::size_t(i)];
            slot.originals[rank++] = {{e.e1[0], e.e1[1], e.e1[2]}, e.flags};
        }
    }
    mRewrite(slot.origin, full);
}

namespace {
/// The entries @a full keeps in @a stored, in order.
void store(const FieldCache::Block& full, const FieldCache::Stored& stored) {
    int rank = 0;
    for (int i = 0; i < 512; ++i)
        if (stored.keeps(i)) stored.at(rank++) = full[std::size_t(i)];
}
/// @a stored's entries into @a full, with kLeftOut where it kept none.
void expand(const FieldCache::Stored& stored, FieldCache::Block& full) {
    for (int i = 0; i < 512; ++i) {
        const FieldCache::Entry* e = stored.find(i);
        full[std::size_t(i)] = e ? *e : kLeftOut;
    }
}
}  // namespace

FieldCache::Held FieldCache::acquire(const Coord& origin, Workspace& work, bool complete) {
    const auto fits = [complete](const Slot& s) {
        return s.ready && (!complete || s.block.complete());
    };
    {
        std::shared_lock<std::shared_mutex> lock(mMutex);
        const auto it = mIndex.find(origin);
        if (it != mIndex.end()) {
            Slot& s = mSlots[it->second];
            if (fits(s)) {
                s.pins.fetch_add(1);
                s.referenced.store(true, std::memory_order_relaxed);
                return {&s.block, &s};
            }
        }
    }
    std::unique_lock<std::shared_mutex> lock(mMutex);
    for (auto it = mIndex.find(origin); it != mIndex.end(); it = mIndex.find(origin)) {
        Slot& s = mSlots[it->second];
        if (fits(s)) {
            s.pins.fetch_add(1);
            s.referenced.store(true, std::memory_order_relaxed);
            return {&s.block, &s};
        }
        if (s.ready) {
            // Kept in part and asked in full: this one replaces it, and holders of the part
            // keep reading it until they let go.
            s.replaced = true;
            mReplaced.push_back(it->second);
            mIndex.erase(it);
            ++mCompleted;
            break;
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
        Stored chosen;
        compute(origin, work, complete, chosen);
        lock.lock();
        s.block = chosen;
        allocatePages(s);
        lock.unlock();
        if (mRewrite) rewrite(s, *work.block);
        store(*work.block, s.block);
    } catch (...) {
        if (!lock.owns_lock()) lock.lock();
        mIndex.erase(origin);  // no half-made block for the next thread to find
        s.pins.store(0);
        freeSlot(id);
        mFilled.notify_all();
        throw;
    }
    lock.lock();
    s.ready = true;
    ++mComputed;
    mFilled.notify_all();
    return {&s.block, &s};
}

void FieldCache::release(const Held& held) {
    if (held.slot) held.slot->pins.fetch_sub(1);
}

void FieldCache::setRewrite(Rewrite rewrite) {
    mRewrite = std::move(rewrite);
    tbb::enumerable_thread_specific<std::unique_ptr<Block>> blocks;
    tbb::parallel_for(std::size_t(0), mSlots.size(), [&](std::size_t i) {
        Slot& s = mSlots[i];
        if (!s.ready || s.replaced) return;
        auto& full = blocks.local();
        if (!full) full.reset(new Block);
        expand(s.block, *full);
        this->rewrite(s, *full);
        store(*full, s.block);
    });
}

void FieldCache::restore() {
    for (Slot& s : mSlots) {
        if (!s.originals) continue;
        for (int r = 0; r < s.block.count; ++r) {
            Entry& e = s.block.at(r);
            std::copy(s.originals[std::size_t(r)].e1, s.originals[std::size_t(r)].e1 + 3, e.e1);
            e.flags = s.originals[std::size_t(r)].flags;
        }
        s.originals.reset();
    }
    mRewrite = nullptr;
}

CachedField::CachedField(FieldCache& cache)
    : mCache(&cache),
      mMap(cache.volume().grid->transform()),
      mSide(cache.polarity() == Polarity::LevelSet ? 1.0 : -1.0),
      mWork(cache.volume(), cache.kernel()) {}

CachedField::CachedField(const CachedField& other) : CachedField(*other.mCache) {}

void CachedField::releaseMemo() {
    for (FieldCache::Held& h : mMemo) {
        mCache->release(h);
        h = {};
    }
}

const FieldCache::Stored& CachedField::block(const Coord& origin, bool complete) {
    const int slot = ((origin[0] >> 3) * 5 + (origin[1] >> 3) * 3 + (origin[2] >> 3)) & (kMemo - 1);
    if (mMemo[slot].block == nullptr || mMemoKey[slot] != origin ||
        (complete && !mMemo[slot].block->complete())) {
        // Acquire before release: on a small cache the block let go could be the one asked.
        const FieldCache::Held held = mCache->acquire(origin, mWork, complete);
        mCache->release(mMemo[slot]);
        mMemo[slot] = held;
        mMemoKey[slot] = origin;
    }
    return *mMemo[slot].block;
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
        static constexpr int kOffset[8] = {0, 1, 8, 9, 64, 65, 72, 73};
        const Coord origin(base[0] & ~7, base[1] & ~7, base[2] & ~7);
        const auto first = int(openvdb::FloatTree::LeafNodeType::coordToOffset(base));
        const FieldCache::Stored* b = &block(origin);
        bool kept = true;
        for (int i = 0; i < 8 && kept; ++i) kept = (c[i] = b->find(first + kOffset[i])) != nullptr;
        if (!kept) {
            b = &block(origin, true);
            for (int i = 0; i < 8; ++i) c[i] = b->find(first + kOffset[i]);
        }
    } else {
        // The corners' blocks take distinct places in the memo, so none lets another go; a
        // block asked again in full does, so the corners are found again after it.
        for (int i = 0; i < 8; ++i) {
            const Coord v = base.offsetBy(i >> 2, (i >> 1) & 1, i & 1);
            const Coord origin(v[0] & ~7, v[1] & ~7, v[2] & ~7);
            c[i] = block(origin).find(int(openvdb::FloatTree::LeafNodeType::coordToOffset(v)));
            if (!c[i]) {
                block(origin, true);
                i = -1;
            }
        }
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
