// util/Allocator.h: what leaveToExit is given lives on only once the process (main) has
// chosen to skip freeing at exit; before that, a library user's volumes are freed as usual.
#include <gtest/gtest.h>
#include <vdbhatch/util/Allocator.h>

#include <memory>

namespace vdbhatch {
namespace {

TEST(TestAllocator, LeaveToExitKeepsObjectsOnlyOnceAsked) {
    // One test, in this order: once asked, the process keeps asking.
    auto before = std::make_shared<int>(1);
    const std::weak_ptr<int> freed = before;
    leaveToExit(before);
    before.reset();
    EXPECT_TRUE(freed.expired());

    skipFreeingAtExit();
    auto after = std::make_shared<int>(2);
    const std::weak_ptr<int> kept = after;
    leaveToExit(after);
    after.reset();
    ASSERT_FALSE(kept.expired());
    EXPECT_EQ(*kept.lock(), 2);
    leaveToExit(nullptr);  // nothing to keep: no effect
}

}  // namespace
}  // namespace vdbhatch
