#include <vdbhatch/util/BlockPool.h>
#include <vdbhatch/util/LargeArray.h>

#include <algorithm>
#include <cstdint>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace vdbhatch {

namespace {

// A free block's first word is the next free block; a batch's first block keeps the next
// batch in its second word.
void*& nextBlock(void* block) { return static_cast<void**>(block)[0]; }
void*& nextBatch(void* block) { return static_cast<void**>(block)[1]; }

/// The reservation is made writable this much at a time: whole huge pages.
constexpr std::size_t kCommitStep = 16 * kHugePageBytes;

}  // namespace

BlockPool::BlockPool(std::size_t blockBytes, std::size_t capacity) : mBlockBytes(blockBytes) {
    if (blockBytes < 2 * sizeof(void*) || blockBytes % 16 != 0) return;
    const std::size_t length = capacity / kCommitStep * kCommitStep;
    if (length == 0) return;
    // Address space only: refill makes it writable a step at a time, and a page takes memory
    // when first written.
    void* start = mapOnHugePageBoundary(length, false, mMapping, mMappedBytes);
    if (!start) return;
    mBegin = static_cast<char*>(start);
    mEnd = mBegin + length;
    mNext = mCommitted = mBegin;
}

BlockPool::~BlockPool() {
#if defined(__linux__)
    if (mMapping) munmap(mMapping, mMappedBytes);
#endif
}

void* BlockPool::allocate(Cache& cache) {
    if (!cache.head && cache.fresh == cache.freshEnd) refill(cache);
    if (void* block = cache.head) {
        cache.head = nextBlock(block);
        --cache.count;
        return block;
    }
    if (cache.fresh == cache.freshEnd) return nullptr;
    void* block = cache.fresh;
    cache.fresh += mBlockBytes;
    return block;
}

void BlockPool::deallocate(Cache& cache, void* p) {
    nextBlock(p) = cache.head;
    cache.head = p;
    if (++cache.count < 2 * kBatch) return;
    // Give a batch back, so that what one thread frees another can take: the viewer frees a
    // volume on one thread and loads the next on all of them.
    void* batch = cache.head;
    void* last = batch;
    for (std::size_t i = 1; i < kBatch; ++i) last = nextBlock(last);
    cache.head = nextBlock(last);
    cache.count -= kBatch;
    nextBlock(last) = nullptr;
    const std::lock_guard<std::mutex> lock(mMutex);
    nextBatch(batch) = mBatches;
    mBatches = batch;
}

bool BlockPool::commitThrough(const char* end) {
#if defined(__linux__)
    while (mCommitted < end) {
        const std::size_t step = std::min<std::size_t>(kCommitStep, std::size_t(mEnd - mCommitted));
        if (mprotect(mCommitted, step, PROT_READ | PROT_WRITE) != 0) return false;
#if defined(MADV_HUGEPAGE)
        madvise(mCommitted, step, MADV_HUGEPAGE);  // advice: without it, ordinary pages
#endif
        mCommitted += step;
    }
    return true;
#else
    (void)end;
    return false;
#endif
}

void BlockPool::refill(Cache& cache) {
    const std::lock_guard<std::mutex> lock(mMutex);
    if (mBatches) {
        cache.head = mBatches;
        mBatches = nextBatch(mBatches);
        cache.count = kBatch;
        return;
    }
    const std::size_t left = static_cast<std::size_t>(mEnd - mNext) / mBlockBytes;
    const std::size_t n = left < kBatch ? left : kBatch;
    if (!commitThrough(mNext + n * mBlockBytes)) return;  // the system refuses more: the heap
    // A run of untouched blocks: were they threaded into a list here, their first writes
    // (page faults, a huge page cleared) would happen under the lock, and the other threads
    // would wait for them (a perf timeline of loading foot at 512^3 had one of its two
    // threads idle half the time).
    cache.fresh = mNext;
    cache.freshEnd = mNext + n * mBlockBytes;
    mNext = cache.freshEnd;
}

std::size_t BlockPool::blocksTaken() const {
    const std::lock_guard<std::mutex> lock(mMutex);
    return static_cast<std::size_t>(mNext - mBegin) / mBlockBytes;
}

}  // namespace vdbhatch
