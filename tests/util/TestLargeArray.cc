// largeArray: small arrays from the heap, large ones mapped on a huge page boundary; both
// writable end to end and freed by the way they were allocated (the sanitized suite checks
// the frees).
#include <gtest/gtest.h>
#include <vdbhatch/util/LargeArray.h>

#include <cstdint>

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
