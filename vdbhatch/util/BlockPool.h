/// @file BlockPool.h
/// @brief Blocks of one size from one reserved range of huge pages: the grid's leaf buffers.
///
/// OpenVDB allocates every leaf's buffer on its own, with `new float[512]`. Taken from the
/// heap, each 4 KiB page of them faults when first written, and on this project's machines a
/// fault costs microseconds: loading foot at 512^3 spent 0.33 of its 0.55 s there (glibc's
/// huge-page tunable, which takes the whole heap to huge pages, measured it). The pool takes
/// only blocks of its one size to huge pages, so nothing else the process allocates grows.
#pragma once

#include <cstddef>
#include <cstdint>
#include <mutex>
#include <utility>
#include <vector>

namespace vdbhatch {

/// Hands out blocks of one size from an address range reserved once. Threads take and give
/// back blocks through a Cache of their own and meet at the pool's lock only once a batch.
/// Freed blocks are reused, by any thread; release gives the system back the pages that lie
/// wholly in freed blocks, for a run that lets go of much of a grid (a drawing keeps only the
/// leaves its surface can reach).
class BlockPool {
public:
    /// A thread's blocks at hand: blocks given back, in a list threaded through them, and a
    /// run of blocks never used. Trivial, so that it can be thread_local inside operator new.
    struct Cache {
        void* head = nullptr;
        std::size_t count = 0;
        char* fresh = nullptr;     ///< the run of unused blocks, untouched: written first by
        char* freshEnd = nullptr;  ///< their user, not while the pool's lock is held
    };

    /// Reserves address space for about @a capacity bytes of blocks of @a blockBytes (a
    /// multiple of 16, at least 32), on a huge page boundary: no memory until blocks are
    /// written, then huge pages (MADV_HUGEPAGE) where the kernel has them. Where reserving
    /// fails (not Linux, or an address-space limit) the pool is empty and allocate says so.
    BlockPool(std::size_t blockBytes, std::size_t capacity);
    ~BlockPool();
    BlockPool(const BlockPool&) = delete;
    BlockPool& operator=(const BlockPool&) = delete;

    /// A block, or null once the reservation is spent (allocate elsewhere then).
    void* allocate(Cache& cache);

    /// Whether @a p lies in the reservation: a block this pool gave.
    bool owns(const void* p) const {
        const auto at = reinterpret_cast<std::uintptr_t>(p);
        return at >= reinterpret_cast<std::uintptr_t>(mBegin) &&
               at < reinterpret_cast<std::uintptr_t>(mEnd);
    }

    /// Takes back a block @a p that allocate gave (through any thread's cache).
    void deallocate(Cache& cache, void* p);

    /// How many blocks the reservation has given so far, in use or free: reuse keeps it low.
    std::size_t blocksTaken() const;

    /// Gives back to the system (MADV_DONTNEED) every page that lies wholly in blocks given
    /// back to the pool, once they add up to at least @a atLeast bytes; the blocks stay the
    /// pool's, handed out again as fresh ones (the system clears their pages when they are
    /// written). Blocks still in a thread's Cache are not counted. Returns the bytes given back.
    std::size_t release(std::size_t atLeast);

    /// Blocks a cache takes from the pool or gives back to it at once.
    static constexpr std::size_t kBatch = 64;

private:
    void refill(Cache& cache);
    /// Makes the reservation writable up to @a end; false where the system refuses.
    bool commitThrough(const char* end);

    std::size_t mBlockBytes;
    void* mMapping = nullptr;  ///< the reservation as mapped, huge page alignment included
    std::size_t mMappedBytes = 0;
    char* mBegin = nullptr;  ///< the first block
    char* mEnd = nullptr;
    mutable std::mutex mMutex;
    char* mNext = nullptr;           ///< the first block never handed out
    char* mCommitted = nullptr;      ///< the end of what is writable
    void* mBatches = nullptr;        ///< batches given back: lists of blocks, chained
    std::size_t mBatchedBlocks = 0;  ///< how many blocks mBatches holds
    /// Runs of blocks whose pages went back to the system: refill hands them out as fresh.
    std::vector<std::pair<char*, char*>> mReleased;
};

}  // namespace vdbhatch
