// BlockPool: the leaf buffers' pool behind the programs' array new (tools/LeafBufferPool.cc).
// Blocks are distinct, aligned and writable; freed ones are taken again, also by another
// thread; a spent reservation says so instead of handing out memory it does not have.
#include <gtest/gtest.h>
#include <tbb/parallel_for.h>
#include <vdbhatch/util/BlockPool.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <random>
#include <set>
#include <thread>
#include <vector>

#include "TestUtil.h"

#if defined(__linux__)
#include <sys/mman.h>
#include <unistd.h>
#endif

namespace vdbhatch {
namespace {

constexpr std::size_t kBlock = 2048;  // a FloatTree leaf's buffer
constexpr std::size_t kCapacity = std::size_t(64) << 20;

bool linux() {
#if defined(__linux__)
    return true;
#else
    return false;
#endif
}

TEST(TestBlockPool, BlocksAreDistinctAlignedAndHoldWhatIsWritten) {
    if (!linux()) GTEST_SKIP() << "the pool maps memory only on Linux";
    BlockPool pool(kBlock, kCapacity);
    BlockPool::Cache cache;
    std::vector<unsigned char*> blocks;
    for (int i = 0; i < 1000; ++i) {
        auto* p = static_cast<unsigned char*>(pool.allocate(cache));
        ASSERT_NE(p, nullptr);
        EXPECT_TRUE(pool.owns(p));
        EXPECT_EQ(reinterpret_cast<std::uintptr_t>(p) % 16, 0u);  // as operator new[] must
        std::memset(p, i & 0xff, kBlock);
        blocks.push_back(p);
    }
    for (std::size_t i = 0; i < blocks.size(); ++i) {
        EXPECT_EQ(blocks[i][0], i & 0xff);
        EXPECT_EQ(blocks[i][kBlock - 1], i & 0xff);
    }
    if (test::transparentHugePagesOffered()) {
        EXPECT_TRUE(test::adviseHugePagesAt(blocks.back()));
    }
    std::sort(blocks.begin(), blocks.end());
    for (std::size_t i = 1; i < blocks.size(); ++i) EXPECT_GE(blocks[i] - blocks[i - 1], kBlock);
    int onTheStack = 0;
    std::vector<char> onTheHeap(kBlock);
    EXPECT_FALSE(pool.owns(&onTheStack));
    EXPECT_FALSE(pool.owns(onTheHeap.data()));
    for (auto* p : blocks) pool.deallocate(cache, p);
}

TEST(TestBlockPool, FreedBlocksAreTakenAgainByAnyThread) {
    if (!linux()) GTEST_SKIP() << "the pool maps memory only on Linux";
    BlockPool pool(kBlock, kCapacity);
    constexpr std::size_t kCount = 20 * BlockPool::kBatch;
    std::vector<void*> blocks(kCount);
    {
        BlockPool::Cache cache;
        for (auto& p : blocks) p = pool.allocate(cache);
        for (auto* p : blocks) pool.deallocate(cache, p);
    }
    const std::size_t taken = pool.blocksTaken();
    // Another thread, with a cache of its own, gets the blocks the first gave back: all but
    // what stayed in the first thread's cache (less than two batches).
    std::thread other([&] {
        BlockPool::Cache cache;
        for (auto& p : blocks) p = pool.allocate(cache);
    });
    other.join();
    EXPECT_LE(pool.blocksTaken(), taken + 2 * BlockPool::kBatch);
    EXPECT_EQ(std::set<void*>(blocks.begin(), blocks.end()).size(), kCount);
}

TEST(TestBlockPool, ThreadsTakingAndFreeingAtOnceShareNoBlock) {
    if (!linux()) GTEST_SKIP() << "the pool maps memory only on Linux";
    BlockPool pool(kBlock, kCapacity);
    constexpr std::size_t kRounds = 2000;
    std::vector<void*> held(kRounds);
    tbb::parallel_for(std::size_t(0), kRounds, [&](std::size_t i) {
        thread_local BlockPool::Cache cache;
        // Each round writes its number through its blocks and reads it back before freeing
        // them: a block handed to two rounds at once would show the other's number.
        void* mine[8];
        for (auto& p : mine) {
            p = pool.allocate(cache);
            std::fill_n(static_cast<std::size_t*>(p), kBlock / sizeof(std::size_t), i);
        }
        for (auto* p : mine) {
            const auto* words = static_cast<const std::size_t*>(p);
            EXPECT_TRUE(std::all_of(words, words + kBlock / sizeof(std::size_t),
                                    [&](std::size_t w) { return w == i; }));
        }
        held[i] = mine[0];
        for (int k = 1; k < 8; ++k) pool.deallocate(cache, mine[k]);
    });
    EXPECT_EQ(std::set<void*>(held.begin(), held.end()).size(), kRounds);
}

TEST(TestBlockPool, ASpentReservationHandsOutNothing) {
    if (!linux()) GTEST_SKIP() << "the pool maps memory only on Linux";
    BlockPool pool(kBlock, std::size_t(32) << 20);  // one commit step
    BlockPool::Cache cache;
    std::size_t n = 0;
    while (pool.allocate(cache)) ++n;
    EXPECT_EQ(n, (std::size_t(32) << 20) / kBlock);
    EXPECT_EQ(pool.blocksTaken(), n);
    EXPECT_EQ(pool.allocate(cache), nullptr);
}

// Whether the page holding @a p is in memory (mincore).
bool resident(const void* p) {
#if defined(__linux__)
    const auto page = std::uintptr_t(sysconf(_SC_PAGESIZE));
    unsigned char in = 0;
    void* start = reinterpret_cast<void*>(reinterpret_cast<std::uintptr_t>(p) / page * page);
    return mincore(start, 1, &in) == 0 && (in & 1) != 0;
#else
    (void)p;
    return true;
#endif
}

// A pool that let go of many blocks gives their pages back, and hands the blocks out again:
// each once, writable, without taking more of its reservation. Sizes that do not divide a
// page keep the free lists' links of the blocks around the pages given back.
TEST(TestBlockPool, ReleaseGivesBackWhollyFreePagesAndKeepsTheBlocks) {
    if (!linux()) GTEST_SKIP() << "the pool maps memory only on Linux";
    for (const std::size_t size : {kBlock, std::size_t(48), std::size_t(4096 + 80)}) {
        SCOPED_TRACE(size);
        BlockPool pool(size, kCapacity);
        const std::size_t count = (std::size_t(16) << 20) / size;
        std::vector<char*> blocks(count);
        BlockPool::Cache cache;
        for (auto& p : blocks) {
            p = static_cast<char*>(pool.allocate(cache));
            ASSERT_NE(p, nullptr);
            std::memset(p, 0x5a, size);
        }
        // Every other run of about 64 KiB stays in use: the pages of the runs freed around
        // them are given back, but for the pages they share with the runs in use.
        const std::size_t run = (std::size_t(64) << 10) / size + 1;
        std::vector<char*> inUse, freed;
        for (std::size_t i = 0; i < count; ++i) (i / run % 2 ? freed : inUse).push_back(blocks[i]);
        std::mt19937 order(7);
        std::shuffle(freed.begin(), freed.end(), order);
        for (char* p : freed) pool.deallocate(cache, p);
        EXPECT_EQ(pool.release(std::size_t(64) << 20), 0u);  // less than that is free
        const std::size_t back = pool.release(0);
        const std::size_t freedBytes = freed.size() * size;
        EXPECT_GT(back, freedBytes / 2);
        EXPECT_LE(back, freedBytes);
        std::size_t gone = 0;
        for (char* p : freed) gone += resident(p + size / 2) ? 0 : 1;
        EXPECT_GT(gone, freed.size() / 2);
        for (char* p : inUse) {
            ASSERT_TRUE(resident(p));
            ASSERT_EQ(p[0], 0x5a);
            ASSERT_EQ(p[size - 1], 0x5a);
        }
        EXPECT_EQ(pool.release(0), 0u);  // nothing new is free
        // Taken again: the freed blocks (but those left in the cache), none in use.
        const std::size_t taken = pool.blocksTaken();
        std::vector<char*> again(freed.size());
        for (auto& p : again) {
            p = static_cast<char*>(pool.allocate(cache));
            ASSERT_NE(p, nullptr);
            std::memset(p, 0x33, size);
        }
        EXPECT_EQ(pool.blocksTaken(), taken);
        std::set<char*> distinct(again.begin(), again.end());
        EXPECT_EQ(distinct.size(), again.size());
        for (char* p : inUse) ASSERT_EQ(distinct.count(p), 0u);
        for (char* p : inUse) ASSERT_EQ(p[size - 1], 0x5a);
        for (char* p : again) ASSERT_EQ(p[0], 0x33);
    }
}

TEST(TestBlockPool, UnusableSizesGiveAnEmptyPool) {
    BlockPool::Cache cache;
    for (auto [block, capacity] : {std::pair<std::size_t, std::size_t>{kBlock, 0},
                                   {kBlock, std::size_t(1) << 20},  // under one commit step
                                   {8, kCapacity},
                                   {16, kCapacity},
                                   {2040, kCapacity}}) {
        BlockPool pool(block, capacity);
        EXPECT_EQ(pool.allocate(cache), nullptr);
        EXPECT_EQ(pool.blocksTaken(), 0u);
    }
}

}  // namespace
}  // namespace vdbhatch
