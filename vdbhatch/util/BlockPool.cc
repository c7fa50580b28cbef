#include <vdbhatch/util/BlockPool.h>
#include <vdbhatch/util/LargeArray.h>

#include <algorithm>
#include <cstdint>

#if defined(__linux__)
#include <sys/mman.h>
#include <unistd.h>
#endif

namespace vdbhatch {

namespace {

// A free block's first word is the next free block; a batch's first block keeps the next
// batch in its second word and its count of blocks in its third (a batch release rebuilt can
// be short).
void*& nextBlock(void* block) { return static_cast<void**>(block)[0]; }
void*& nextBatch(void* block) { return static_cast<void**>(block)[1]; }
std::size_t& batchCount(void* block) { return static_cast<std::size_t*>(block)[2]; }

/// The reservation is made writable this much at a time: whole huge pages.
constexpr std::size_t kCommitStep = 16 * kHugePageBytes;

}  // namespace

BlockPool::BlockPool(std::size_t blockBytes, std::size_t capacity) : mBlockBytes(blockBytes) {
    if (blockBytes < 3 * sizeof(void*) || blockBytes % 16 != 0) return;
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
    batchCount(batch) = kBatch;
    const std::lock_guard<std::mutex> lock(mMutex);
    nextBatch(batch) = mBatches;
    mBatches = batch;
    mBatchedBlocks += kBatch;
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
        cache.count = batchCount(mBatches);
        mBatches = nextBatch(mBatches);
        mBatchedBlocks -= cache.count;
        return;
    }
    if (!mReleased.empty()) {  // blocks whose pages the system took back: fresh ones again
        std::pair<char*, char*>& run = mReleased.back();
        const std::size_t n = std::min<std::size_t>(
            kBatch, static_cast<std::size_t>(run.second - run.first) / mBlockBytes);
        cache.fresh = run.first;
        cache.freshEnd = run.first + n * mBlockBytes;
        run.first = cache.freshEnd;
        if (run.first == run.second) mReleased.pop_back();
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

std::size_t BlockPool::release(std::size_t atLeast) {
#if defined(__linux__)
    const std::lock_guard<std::mutex> lock(mMutex);
    if (mBatchedBlocks == 0 || mBatchedBlocks * mBlockBytes < atLeast) return 0;
    std::vector<char*> blocks;
    blocks.reserve(mBatchedBlocks);
    for (void* batch = mBatches; batch; batch = nextBatch(batch)) {
        for (void* b = batch; b; b = nextBlock(b)) blocks.push_back(static_cast<char*>(b));
    }
    std::sort(blocks.begin(), blocks.end());
    const long pageSize = sysconf(_SC_PAGESIZE);
    const std::uintptr_t page = pageSize > 0 ? std::uintptr_t(pageSize) : 4096;
    std::vector<char*> kept;  // the blocks that stay in the lists
    std::size_t released = 0;
    for (std::size_t i = 0; i < blocks.size();) {
        // A run of blocks side by side, and the pages wholly inside it.
        std::size_t j = i + 1;
        while (j < blocks.size() && blocks[j] == blocks[j - 1] + mBlockBytes) ++j;
        char* const begin = blocks[i];
        char* const end = blocks[j - 1] + mBlockBytes;
        const std::uintptr_t from =
            (reinterpret_cast<std::uintptr_t>(begin) + page - 1) / page * page;
        const std::uintptr_t to = reinterpret_cast<std::uintptr_t>(end) / page * page;
        std::size_t first = j - i, last = j - i;  // the blocks those pages touch
        if (from < to && madvise(reinterpret_cast<void*>(from), to - from, MADV_DONTNEED) == 0) {
            const auto at = reinterpret_cast<std::uintptr_t>(begin);
            first = (from - at) / mBlockBytes;
            last = (to - at + mBlockBytes - 1) / mBlockBytes;
            // Their contents, the lists' links among them, are gone: they leave the lists
            // and are handed out as fresh blocks.
            mReleased.emplace_back(begin + first * mBlockBytes, begin + last * mBlockBytes);
            released += to - from;
        }
        kept.insert(kept.end(), blocks.begin() + std::ptrdiff_t(i),
                    blocks.begin() + std::ptrdiff_t(i + first));
        kept.insert(kept.end(), blocks.begin() + std::ptrdiff_t(i + last),
                    blocks.begin() + std::ptrdiff_t(j));
        i = j;
    }
    mBatches = nullptr;
    mBatchedBlocks = kept.size();
    for (std::size_t at = 0; at < kept.size(); at += kBatch) {
        const std::size_t n = std::min(kBatch, kept.size() - at);
        for (std::size_t k = 0; k + 1 < n; ++k) nextBlock(kept[at + k]) = kept[at + k + 1];
        nextBlock(kept[at + n - 1]) = nullptr;
        nextBatch(kept[at]) = mBatches;
        batchCount(kept[at]) = n;
        mBatches = kept[at];
    }
    return released;
#else
    (void)atLeast;
    return 0;
#endif
}

std::size_t BlockPool::blocksTaken() const {
    const std::lock_guard<std::mutex> lock(mMutex);
    return static_cast<std::size_t>(mNext - mBegin) / mBlockBytes;
}

}  // namespace vdbhatch
