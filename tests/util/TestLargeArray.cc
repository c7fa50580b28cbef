// largeArray: small arrays from the heap, large ones mapped on a huge page boundary; both
// writable end to end and freed by the way they were allocated (the sanitized suite checks
// the frees).
#include <gtest/gtest.h>
#include <vdbhatch/util/LargeArray.h>

#include <cstdint>
#include <memory>

#include "TestUtil.h"

namespace vdbhatch {
namespace {

TEST(TestLargeArray, SmallAndLargeArraysHoldWhatIsWritten) {
    for (std::size_t count : {std::size_t(0), std::size_t(1), std::size_t(1000),
                              std::size_t(3) << 20}) {  // 24 MiB of doubles: mapped
        LargeArray<double> a = largeArray<double>(count);
        ASSERT_TRUE(a || count == 0);
        for (std::size_t i = 0; i < count; ++i) a[i] = double(i);
        double sum = 0.0;
        for (std::size_t i = 0; i < count; ++i) sum += a[i];
        EXPECT_EQ(sum, count == 0 ? 0.0 : double(count) * double(count - 1) / 2.0);
        if (count == (std::size_t(3) << 20)) {
            EXPECT_NE(a.get_deleter().mapping, nullptr);
            EXPECT_EQ(reinterpret_cast<std::uintptr_t>(a.get()) % (std::uintptr_t(2) << 20), 0u);
        } else {
            EXPECT_EQ(a.get_deleter().mapping, nullptr);
        }
    }
}

// adviseHugePages marks the whole 2 MiB pages inside a heap buffer for transparent huge
// pages (VmFlags "hg" in /proc/self/smaps) and leaves the buffer as it was; a sliver smaller
// than a huge page is left alone.
TEST(TestLargeArray, HeapBuffersCanAskForHugePages) {
    const std::size_t bytes = std::size_t(8) << 20;
    std::unique_ptr<unsigned char[]> buffer(new unsigned char[bytes]);
    adviseHugePages(buffer.get(), bytes);
    adviseHugePages(buffer.get() + 1, 4096);  // no whole huge page: nothing to do
    adviseHugePages(buffer.get(), 0);
    for (std::size_t i = 0; i < bytes; i += 4096) buffer[i] = static_cast<unsigned char>(i >> 12);
    for (std::size_t i = 0; i < bytes; i += 4096)
        ASSERT_EQ(buffer[i], static_cast<unsigned char>(i >> 12));
#if defined(__linux__)
    if (!test::transparentHugePagesOffered()) GTEST_SKIP();
    EXPECT_TRUE(test::adviseHugePagesAt(buffer.get() + bytes / 2));  // the buffer's middle
#endif
}

TEST(TestLargeArray, MovedArraysAreFreedOnce) {
    LargeArray<unsigned char> a = largeArray<unsigned char>(std::size_t(5) << 20);
    a[0] = 1;
    LargeArray<unsigned char> b = std::move(a);
    EXPECT_FALSE(a);
    EXPECT_EQ(b[0], 1);
    b.reset();
    EXPECT_FALSE(b);
}

}  // namespace
}  // namespace vdbhatch
