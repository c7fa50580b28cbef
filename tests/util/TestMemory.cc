#include <gtest/gtest.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/util/Memory.h>

#include <algorithm>
#include <cstdlib>
#include <memory>
#include <vector>

#include "TestUtil.h"

namespace vdbhatch {
namespace {

TEST(TestMemory, SizesReadAsUsersWriteThem) {
    EXPECT_EQ(parseByteSize("2000000"), 2000000u);
    EXPECT_EQ(parseByteSize("64k"), 64u << 10);
    EXPECT_EQ(parseByteSize("512M"), 512u << 20);
    EXPECT_EQ(parseByteSize("512MB"), 512u << 20);
    EXPECT_EQ(parseByteSize("1G"), std::size_t(1) << 30);
    EXPECT_EQ(parseByteSize("1.5GiB"), std::size_t(3) << 29);
    EXPECT_EQ(parseByteSize("2t"), std::size_t(2) << 40);
    EXPECT_EQ(parseByteSize("100B"), 100u);
}

TEST(TestMemory, AnythingElseIsAUsageError) {
    for (const char* bad :
         {"", "G", "0", "0.1", "-1G", "1X", "1.5.2M", "1 G", "1GG", "nan", "1e3", "10000000T"}) {
        try {
            parseByteSize(bad);
            ADD_FAILURE() << "accepted '" << bad << "'";
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), ErrorKind::Usage) << bad;
        }
    }
}

TEST(TestMemory, NamesReadBackExactly) {
    for (const std::size_t bytes : std::vector<std::size_t>{
             1, 1000, 1024, 1536u << 20, std::size_t(1) << 30, (std::size_t(3) << 30) + 1}) {
        EXPECT_EQ(parseByteSize(byteSizeName(bytes)), bytes) << byteSizeName(bytes);
    }
    EXPECT_EQ(byteSizeName(std::size_t(1) << 30), "1G");
    EXPECT_EQ(byteSizeName(1536u << 20), "1536M");
}

TEST(TestMemory, TheMachineAndTheProcessHaveMemory) {
    EXPECT_GT(physicalMemory(), std::size_t(64) << 20);
    EXPECT_LT(defaultMemoryLimit(), physicalMemory());
    EXPECT_EQ(defaultMemoryLimit() % (std::size_t(1) << 20), 0u);
    const char unit = byteSizeName(defaultMemoryLimit()).back();
    EXPECT_TRUE(unit == 'M' || unit == 'G' || unit == 'T') << byteSizeName(defaultMemoryLimit());
    const std::size_t now = residentBytes();
    EXPECT_GT(now, 0u);
    EXPECT_GE(peakResidentBytes() + (std::size_t(1) << 20), now);
}

#if defined(__GLIBC__)
TEST(TestMemory, FreedPagesAreNotHeld) {
    if (test::kSanitized) GTEST_SKIP() << "AddressSanitizer's allocator keeps what is freed";
    // Every other 64 KiB block of 128 MiB freed: the free chunks lie between live ones, where
    // only giving their pages back makes them not held (what a stage leaves for a limit).
    constexpr std::size_t kBlock = 64 << 10;
    std::vector<std::unique_ptr<char[]>> blocks(2048);
    for (auto& b : blocks) {
        b.reset(new char[kBlock]);
        std::fill(b.get(), b.get() + kBlock, char(1));
    }
    for (std::size_t i = 0; i < blocks.size(); i += 2) blocks[i].reset();
    const std::size_t before = residentBytes();
    const std::size_t held = heldBytes();
    EXPECT_LT(held + (std::size_t(32) << 20), before) << before << " resident, " << held << " held";
    EXPECT_LE(held, residentBytes() + (std::size_t(1) << 20));
}
#endif

}  // namespace
}  // namespace vdbhatch
