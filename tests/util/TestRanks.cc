#include <gtest/gtest.h>
#include <vdbhatch/util/Ranks.h>

#include <cstdint>
#include <vector>

namespace vdbhatch {
namespace {

TEST(TestRanks, SharesCoverEveryItemOnceInOrder) {
    for (const std::size_t count : {0u, 1u, 2u, 7u, 100u}) {
        for (int size = 1; size <= 5; ++size) {
            std::size_t next = 0;
            for (int r = 0; r < size; ++r) {
                const auto [first, last] = rankShare(count, r, size);
                EXPECT_EQ(first, next) << count << " over " << size;
                EXPECT_LE(last - first, count / std::size_t(size) + 1);
                next = last;
            }
            EXPECT_EQ(next, count);
        }
    }
}

/// Ranks without MPI, as a test sees them: who it is and how many.
class FixedRanks : public Ranks {
public:
    FixedRanks(int rank, int size) : mRank(rank), mSize(size) {}
    int rank() const override { return mRank; }
    int size() const override { return mSize; }
    std::vector<std::vector<unsigned char>> allGather(const std::vector<unsigned char>&) override {
        return {};
    }

private:
    int mRank, mSize;
};

TEST(TestRanks, OwnShareIsTheRanksShareOrEverything) {
    EXPECT_EQ(ownShare(nullptr, 10), (std::pair<std::size_t, std::size_t>(0, 10)));
    for (int r = 0; r < 3; ++r) {
        const FixedRanks ranks(r, 3);
        EXPECT_EQ(ownShare(&ranks, 10), rankShare(10, r, 3));
    }
}

/// Rank 1 of 3 whose allGather hands back what ranks 0 and 2 would send of two vectors, values
/// i and 10 i at item i.
class MiddleOfThree : public Ranks {
public:
    int rank() const override { return 1; }
    int size() const override { return 3; }
    std::vector<std::vector<unsigned char>> allGather(
        const std::vector<unsigned char>& mine) override {
        std::vector<std::vector<unsigned char>> all(3);
        all[1] = mine;
        for (int r : {0, 2}) {
            const auto [first, last] = rankShare(kCount, r, 3);
            std::vector<int> a, b;
            for (std::size_t i = first; i < last; ++i) {
                a.push_back(int(i));
                b.push_back(10 * int(i));
            }
            ByteWriter out(all[std::size_t(r)]);
            out.putVector(a);
            out.putVector(b);
        }
        return all;
    }
    static constexpr std::size_t kCount = 8;
};

TEST(TestRanks, GatheredSharesFillEveryOtherRanksItems) {
    MiddleOfThree ranks;
    std::vector<int> a(MiddleOfThree::kCount, -1), b(MiddleOfThree::kCount, -1);
    const auto [first, last] = ownShare(&ranks, a.size());
    for (std::size_t i = first; i < last; ++i) {
        a[i] = int(i);
        b[i] = 10 * int(i);
    }
    gatherShares(ranks, a, b);
    for (std::size_t i = 0; i < a.size(); ++i) {
        EXPECT_EQ(a[i], int(i));
        EXPECT_EQ(b[i], 10 * int(i));
    }
    // Shares of another count than the other ranks sent: refused, not read past.
    std::vector<int> shorter(MiddleOfThree::kCount - 3, 0), other(MiddleOfThree::kCount - 3, 0);
    EXPECT_THROW(gatherShares(ranks, shorter, other), std::logic_error);
}

TEST(TestRanks, BytesReadBackAsWritten) {
    std::vector<unsigned char> bytes;
    ByteWriter out(bytes);
    out.put(std::uint32_t(7));
    out.putVector(std::vector<double>{1.5, -2.25});
    out.putVector(std::vector<float>{});
    ByteReader in(bytes);
    EXPECT_EQ(in.get<std::uint32_t>(), 7u);
    std::vector<double> d;
    in.getVector(d);
    EXPECT_EQ(d, (std::vector<double>{1.5, -2.25}));
    std::vector<float> f{1.f};
    in.getVector(f);
    EXPECT_TRUE(f.empty());
    EXPECT_TRUE(in.done());
    EXPECT_THROW(in.get<char>(), std::logic_error);
}

}  // namespace
}  // namespace vdbhatch
