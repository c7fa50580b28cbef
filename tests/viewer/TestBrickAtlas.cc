// The brick atlas on the CPU (viewer/BrickAtlas.h): every sample a block's slot or constant
// stands for is the grid's value there, quantized as the dense brick quantizes it; ranges
// bound them; only blocks that vary take a slot, each its own, naming its block; limits are
// kept.
#include <gtest/gtest.h>
#include <openvdb/tools/LevelSetSphere.h>

#include <array>
#include <limits>
#include <set>

#include "BrickAtlas.h"

namespace vdbhatch::view {
namespace {

/// A level-set sphere straddling the origin (negative block coordinates), an active 8^3 tile
/// of another value touching its band, and the box the viewer would take.
openvdb::FloatGrid::Ptr sceneGrid() {
    auto grid = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(11.0f, {-3.0f, 2.5f, 0.0f},
                                                                         1.0f, 3.0f);
    grid->tree().addTile(1, openvdb::Coord(8, -16, -8), -2.0f, true);
    return grid;
}

TEST(TestBrickAtlas, EverySampleIsTheGridsValueAndRangesBoundThem) {
    const openvdb::FloatGrid::Ptr grid = sceneGrid();
    const openvdb::CoordBBox box = grid->evalActiveVoxelBoundingBox();
    const double lo = -3.0, scale = 65535.0 / 6.0;
    const std::optional<BrickAtlas> atlas = buildBrickAtlas(*grid, box, lo, scale, AtlasLimits{});
    ASSERT_TRUE(atlas);
    const openvdb::Coord n = atlas->tableSize, size = atlas->atlasSize();
    // The table covers the half voxel the rays start in before the box's first centres.
    for (int a = 0; a < 3; ++a) {
        EXPECT_LE(atlas->firstBlock[a] * kAtlasBlock, box.min()[a] - 1);
        EXPECT_GE((atlas->firstBlock[a] + n[a]) * kAtlasBlock, box.max()[a] + 1);
    }
    auto acc = grid->getConstAccessor();
    std::set<std::array<int, 3>> slotsSeen;
    std::size_t stored = 0;
    for (int k = 0; k < n.z(); ++k)
        for (int j = 0; j < n.y(); ++j)
            for (int i = 0; i < n.x(); ++i) {
                const std::size_t b = (std::size_t(k) * n.y() + j) * n.x() + i;
                const std::uint16_t* e = &atlas->table[4 * b];
                const bool inSlot = e[3] == 1;
                if (inSlot) {
                    ++stored;
                    EXPECT_TRUE(slotsSeen.insert({e[0], e[1], e[2]}).second) << "slot used twice";
                    const std::uint16_t* back =
                        &atlas->slotBlocks[4 * ((std::size_t(e[2]) * atlas->slots.y() + e[1]) *
                                                    atlas->slots.x() +
                                                e[0])];
                    EXPECT_EQ((std::array<int, 4>{back[0], back[1], back[2], back[3]}),
                              (std::array<int, 4>{i, j, k, 1}))
                        << "the slot names its block";
                }
                std::uint16_t smallest = 65535, largest = 0;
                for (int z = 0; z < kAtlasSlot; ++z)
                    for (int y = 0; y < kAtlasSlot; ++y)
                        for (int x = 0; x < kAtlasSlot; ++x) {
                            const openvdb::Coord c((atlas->firstBlock.x() + i) * kAtlasBlock + x,
                                                   (atlas->firstBlock.y() + j) * kAtlasBlock + y,
                                                   (atlas->firstBlock.z() + k) * kAtlasBlock + z);
                            const std::uint16_t want = quantizeSample(acc.getValue(c), lo, scale);
                            std::uint16_t got = e[0];
                            if (inSlot) {
                                got = atlas->texels[(std::size_t(e[2] * kAtlasSlot + z) * size.y() +
                                                     e[1] * kAtlasSlot + y) *
                                                        size.x() +
                                                    e[0] * kAtlasSlot + x];
                            }
                            ASSERT_EQ(got, want)
                                << "block " << i << " " << j << " " << k << ", voxel " << c;
                            smallest = std::min(smallest, want);
                            largest = std::max(largest, want);
                        }
                EXPECT_EQ(atlas->ranges[2 * b], smallest);
                EXPECT_EQ(atlas->ranges[2 * b + 1], largest);
                EXPECT_EQ(inSlot, smallest != largest) << "a slot only for a block that varies";
            }
    EXPECT_EQ(stored, atlas->usedSlots);
    EXPECT_GT(stored, 0u);
    EXPECT_LT(stored, std::size_t(n.x()) * n.y() * n.z()) << "inside and outside need no slot";
    EXPECT_GE(std::size_t(atlas->slots.x()) * atlas->slots.y() * atlas->slots.z(), stored);
}

TEST(TestBrickAtlas, ATableOrAtlasPastItsLimitIsRefused) {
    const openvdb::FloatGrid::Ptr grid = sceneGrid();
    const openvdb::CoordBBox box = grid->evalActiveVoxelBoundingBox();
    AtlasLimits limits;
    limits.maxBytes = 4096;
    EXPECT_FALSE(buildBrickAtlas(*grid, box, -3.0, 1000.0, limits));
    limits = AtlasLimits{};
    limits.maxBlocks = 8;
    EXPECT_FALSE(buildBrickAtlas(*grid, box, -3.0, 1000.0, limits));
    limits = AtlasLimits{};
    limits.maxSize = 18;  // two slots per axis
    EXPECT_FALSE(buildBrickAtlas(*grid, box, -3.0, 1000.0, limits));
    // A box at the edge of the 32-bit index space is left to the dense brick.
    auto edge = openvdb::FloatGrid::create(0.0f);
    edge->tree().setValue(openvdb::Coord(std::numeric_limits<int>::max() - 3, 0, 0), 1.0f);
    EXPECT_FALSE(
        buildBrickAtlas(*edge, edge->evalActiveVoxelBoundingBox(), 0.0, 1000.0, AtlasLimits{}));
    // The same grid packs the same way.
    const auto a = buildBrickAtlas(*grid, box, -3.0, 1000.0, AtlasLimits{});
    const auto b = buildBrickAtlas(*grid, box, -3.0, 1000.0, AtlasLimits{});
    ASSERT_TRUE(a && b);
    EXPECT_EQ(a->table, b->table);
    EXPECT_EQ(a->texels, b->texels);
}

}  // namespace
}  // namespace vdbhatch::view
