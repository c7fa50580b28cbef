// Empty-space leaping on the CPU (viewer/EmptySpace.h): each block's class follows from its
// range as the shader compared it, and an empty block's code never vouches for a block the
// rays must look into: it is the Chebyshev distance to the nearest such block, found here
// by brute force, capped at what a byte holds.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <random>

#include "EmptySpace.h"

namespace vdbhatch::view {
namespace {

std::uint16_t texture(float v) { return std::uint16_t(std::lround(v * 65535.f)); }

/// Ranges for blocks in x order: each a [lo, hi] in texture units.
std::vector<std::uint16_t> rangesOf(std::initializer_list<std::pair<float, float>> blocks) {
    std::vector<std::uint16_t> ranges;
    for (const auto& [lo, hi] : blocks) {
        ranges.push_back(texture(lo));
        ranges.push_back(texture(hi));
    }
    return ranges;
}

TEST(TestEmptySpace, FirstHitMarchesCrossingsHitsSolidsAndLeapsTheRest) {
    RayTarget density;                             // the object where value > iso
    density.iso = float(texture(0.5f)) / 65535.f;  // exactly what block 3 holds
    const auto ranges = rangesOf({{0.1f, 0.2f}, {0.4f, 0.6f}, {0.7f, 0.9f}, {0.5f, 0.5f}});
    const std::vector<std::uint8_t> codes = blockCodes(ranges, openvdb::Coord(4, 1, 1), density);
    EXPECT_EQ(codes[0], kFirstLeap);  // wholly outside, beside a crossing
    EXPECT_EQ(codes[1], kMarchBlock);
    EXPECT_EQ(codes[2], kSolidBlock);
    EXPECT_EQ(codes[3], kMarchBlock);  // touches the iso-value

    RayTarget levelSet = density;  // the object where value < iso
    levelSet.outside = 1.f;
    const std::vector<std::uint8_t> flipped = blockCodes(ranges, openvdb::Coord(4, 1, 1), levelSet);
    EXPECT_EQ(flipped[0], kSolidBlock);
    EXPECT_EQ(flipped[1], kMarchBlock);
    EXPECT_EQ(flipped[2], kFirstLeap);
}

TEST(TestEmptySpace, DvrMarchesBlocksWhoseRangeMeetsTheWindow) {
    RayTarget dvr;
    dvr.dvr = true;
    dvr.iso = 0.5f;
    dvr.window = 0.125f;
    // Below the window, reaching into it from below, solid above it (empty to DVR), spanning it.
    const auto ranges = rangesOf({{0.f, 0.3f}, {0.f, 0.4f}, {0.7f, 1.f}, {0.f, 1.f}});
    const std::vector<std::uint8_t> codes = blockCodes(ranges, openvdb::Coord(4, 1, 1), dvr);
    EXPECT_GE(codes[0], kFirstLeap);
    EXPECT_EQ(codes[1], kMarchBlock);
    EXPECT_GE(codes[2], kFirstLeap);
    EXPECT_EQ(codes[3], kMarchBlock);
}

TEST(TestEmptySpace, LeapsAreTheChebyshevDistanceToTheNearestBlockToLookInto) {
    const openvdb::Coord n(13, 9, 7);
    const std::size_t count = std::size_t(n.x()) * n.y() * n.z();
    std::mt19937 random(7);
    RayTarget target;
    target.iso = 0.5f;
    for (int density : {1, 30, 400}) {  // sparse to crowded: 1 in `density` blocks holds iso
        std::vector<std::uint16_t> ranges(2 * count);
        for (std::size_t i = 0; i < count; ++i) {
            const bool crossing = random() % std::uint32_t(density) == 0;
            ranges[2 * i] = texture(crossing ? 0.4f : 0.1f);
            ranges[2 * i + 1] = texture(crossing ? 0.6f : 0.2f);
        }
        const std::vector<std::uint8_t> codes = blockCodes(ranges, n, target);
        for (int z = 0; z < n.z(); ++z)
            for (int y = 0; y < n.y(); ++y)
                for (int x = 0; x < n.x(); ++x) {
                    const std::size_t i = (std::size_t(z) * n.y() + y) * n.x() + x;
                    if (codes[i] == kMarchBlock) {
                        EXPECT_EQ(ranges[2 * i], texture(0.4f));
                        continue;
                    }
                    int nearest = 255;
                    for (std::size_t j = 0; j < count; ++j) {
                        if (ranges[2 * j] != texture(0.4f)) continue;
                        const int jx = int(j % n.x()), jy = int(j / n.x() % n.y()),
                                  jz = int(j / (std::size_t(n.x()) * n.y()));
                        nearest = std::min(nearest, std::max({std::abs(jx - x), std::abs(jy - y),
                                                              std::abs(jz - z)}));
                    }
                    EXPECT_EQ(codes[i], std::min(255, nearest - 1 + kFirstLeap))
                        << "block " << x << " " << y << " " << z << ", 1 in " << density;
                }
    }
}

TEST(TestEmptySpace, AGridWithNothingToLookIntoLeapsAsFarAsAByteSays) {
    const openvdb::Coord n(3, 2, 1);
    const std::vector<std::uint16_t> ranges(12, 0);
    RayTarget target;
    target.iso = 0.5f;
    for (std::uint8_t code : blockCodes(ranges, n, target)) EXPECT_EQ(code, 255);
}

}  // namespace
}  // namespace vdbhatch::view
