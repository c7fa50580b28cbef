// The .vdb layout check (VdbLayout.h): every shared file and every scalar type passes it and
// agrees with OpenVDB's own reading; every cut and every flipped byte is refused or read
// whole, as an input error and never anything else; `info --verify` finds what it promises.
#include <gtest/gtest.h>
#include <openvdb/tools/LevelSetSphere.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/io/VdbLayout.h>
#include <vdbhatch/io/VolumeFile.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "TestUtil.h"

namespace vdbhatch {
namespace {

using test::contains;
using test::errorMessage;
using test::readBytes;

namespace fs = std::filesystem;

constexpr std::uint32_t kNone = openvdb::io::COMPRESS_NONE, kZip = openvdb::io::COMPRESS_ZIP,
                        kBlosc = openvdb::io::COMPRESS_BLOSC,
                        kMask = openvdb::io::COMPRESS_ACTIVE_MASK;

void writeGrids(const std::string& path, const openvdb::GridPtrVec& grids,
                std::uint32_t compression = kBlosc | kMask) {
    openvdb::io::File file(path);
    file.setCompression(compression);
    file.write(grids);
    file.close();
}

/// A sphere's distance field. Not marked as a level set: OpenVDB never zips level sets, and
/// the zip path is to be walked too.
openvdb::FloatGrid::Ptr sphere(float radius = 6.0f) {
    auto g = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(radius, openvdb::Vec3f(0),
                                                                      0.5f, 3.0f);
    g->setName("sphere");
    g->setGridClass(openvdb::GRID_UNKNOWN);
    return g;
}

/// Loads @a path as a user would; true when it loads, false on an input error; anything else
/// (another exception, another kind of error) fails the test.
bool loadsOrIsRefused(const std::string& path) {
    try {
        loadVolume(path);
        return true;
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Input) << e.what();
        return false;
    } catch (const std::exception& e) {
        ADD_FAILURE() << "not a vdbhatch error: " << e.what();
        return false;
    }
}

class TestVdbLayout : public ::testing::Test {
protected:
    void SetUp() override { initialize(); }
    test::TempDir mDir;
};

TEST_F(TestVdbLayout, EverySharedFilePassesAndItsCountsAreOpenVdbs) {
    const std::string root = test::sharedDataDir();
    if (root.empty()) GTEST_SKIP() << "no shared data folder";
    int walked = 0;
    for (const auto& e : fs::directory_iterator(root + "/vdb")) {
        const std::string path = e.path().string();
        SCOPED_TRACE(path);
        const VdbLayout layout = readVdbLayout(path, VdbCheck::Payload);
        openvdb::io::File file(path);
        file.open(false);
        for (const VdbGridLayout& g : layout.grids) {
            if (!g.treeChecked) continue;
            const auto grid = file.readGrid(readableGridName(g));
            EXPECT_EQ(g.activeVoxels, grid->activeVoxelCount()) << g.name;
            if (g.recordedVoxels) {
                EXPECT_EQ(*g.recordedVoxels, grid->activeVoxelCount());
            }
            ++walked;
        }
        file.close();
    }
    EXPECT_GE(walked, 8);
}

TEST_F(TestVdbLayout, EveryScalarTypeCompressionAndHalfFloatIsWalkedAndReads) {
    auto f = sphere();
    auto d =
        openvdb::tools::createLevelSetSphere<openvdb::DoubleGrid>(5.0, openvdb::Vec3d(0), 0.5, 3.0);
    d->setName("double");
    auto i = openvdb::Int32Grid::create(0);
    i->setName("labels");
    i->tree().setValue(openvdb::Coord(1, 2, 3), 42);
    i->tree().addTile(2, openvdb::Coord(128, 0, 0), 7, true);  // an active 128^3 tile
    auto b = openvdb::BoolGrid::create(false);
    b->setName("mask");
    b->tree().setValue(openvdb::Coord(-9, 4, 1), true);
    auto half = sphere(4.0f);
    half->setName("half");
    half->setSaveFloatAsHalf(true);
    auto vec = openvdb::Vec3SGrid::create();
    vec->setName("sphere");  // the same name again: OpenVDB stores it as "sphere[1]"
    vec->tree().setValue(openvdb::Coord(0), openvdb::Vec3s(1, 2, 3));

    for (const std::uint32_t compression : {kNone, kZip, kZip | kMask, kBlosc | kMask}) {
        SCOPED_TRACE(compression);
        const std::string path = mDir.file("all.vdb");
        writeGrids(path, {f, d, i, b, half, vec}, compression);
        const VdbLayout layout = readVdbLayout(path, VdbCheck::Payload);
        ASSERT_EQ(layout.grids.size(), 6u);
        for (std::size_t n = 0; n < 5; ++n) {
            EXPECT_TRUE(layout.grids[n].treeChecked) << layout.grids[n].name;
            LoadOptions o;
            o.gridName = layout.grids[n].name;
            const Volume v = loadVolume(path, o);
            EXPECT_EQ(v.grid->activeVoxelCount(), layout.grids[n].activeVoxels) << o.gridName;
        }
        EXPECT_TRUE(layout.grids[4].halfFloat);
        EXPECT_FALSE(layout.grids[5].scalar);
        EXPECT_FALSE(layout.grids[5].treeChecked);
        EXPECT_EQ(readableGridName(layout.grids[5]), "sphere[1]");
        EXPECT_EQ(layout.grids[2].activeVoxels, 1u + 128u * 128u * 128u);
        for (const GridCheck& c : verifyVdb(path)) EXPECT_TRUE(c.problems.empty()) << c.name;
    }
}

// OpenVDB pads the delayed-load record of a grid with under 128 leaves to 128 bytes before
// compressing it: such grids are whole, not damaged (a sphere with 64 leaves was refused).
TEST_F(TestVdbLayout, GridsOfFewLeavesAreWhole) {
    for (const int leaves : {1, 7, 64, 127, 128, 300}) {
        auto g = openvdb::FloatGrid::create(0.0f);
        g->setName("few");
        for (int i = 0; i < leaves; ++i) g->tree().setValue(openvdb::Coord(8 * i, 0, 0), 1.0f);
        const std::string path = mDir.file("few.vdb");
        writeGrids(path, {g});
        EXPECT_EQ(readVdbLayout(path).grids[0].leaves, std::uint64_t(leaves));
        EXPECT_EQ(loadVolume(path).grid->activeVoxelCount(), openvdb::Index64(leaves));
    }
}

// Every prefix of a file is refused before OpenVDB reads anything: the check needs the whole
// structure, up to the last grid's end position.
TEST_F(TestVdbLayout, EveryCutIsRefusedAsDamaged) {
    const std::string whole = mDir.file("whole.vdb");
    writeGrids(whole, {sphere(3.0f)});
    const std::string bytes = readBytes(whole);
    const std::string cut = mDir.file("cut.vdb");
    for (std::size_t n = 0; n < bytes.size(); n += std::max<std::size_t>(1, n / 64)) {
        test::writeFile(cut, bytes.substr(0, n));
        const std::string msg = errorMessage([&] { readVdbLayout(cut); });
        ASSERT_TRUE(contains(msg, cut)) << n << ": " << msg;
    }
    EXPECT_NO_THROW(readVdbLayout(whole));
}

// The cases of issue 18, row 1: a cut at 100 or 150 bytes, a flipped byte in the header.
TEST_F(TestVdbLayout, CutHeadersAndHugeLengthsAreNamedWithTheirByte) {
    const std::string whole = mDir.file("whole.vdb");
    writeGrids(whole, {sphere()});
    const std::string bytes = readBytes(whole);
    const std::string path = mDir.file("bad.vdb");
    for (const std::size_t n : {4u, 60u, 100u, 150u}) {
        test::writeFile(path, bytes.substr(0, n));
        const std::string msg = errorMessage([&] { loadVolume(path); });
        EXPECT_TRUE(contains(msg, n < 8 ? "not an OpenVDB file" : "damaged OpenVDB file")) << msg;
        EXPECT_FALSE(contains(msg, "grids in file: none")) << msg;
    }
    // The first grid's name length (after the 57-byte header, the file metadata count and
    // the grid count) set to 1.1 GB: named and refused, nothing allocated.
    std::string big = bytes;
    const std::size_t nameLength = 8 + 4 + 8 + 1 + 36 + 4 + 4;
    big[nameLength + 3] = '\x44';
    test::writeFile(path, big);
    const std::string msg = errorMessage([&] { loadVolume(path); });
    EXPECT_TRUE(contains(msg, "grid name")) << msg;
    EXPECT_TRUE(contains(msg, "byte " + std::to_string(nameLength))) << msg;
}

// Flipped bytes anywhere: each file is either refused as input or read; nothing else escapes
// (no crash: the suite also runs under AddressSanitizer). Position by position through the
// header and the first nodes, then at random through the rest.
TEST_F(TestVdbLayout, FlippedBytesAreRefusedOrReadNeverAnythingElse) {
    for (const std::uint32_t compression : {kZip | kMask, kBlosc | kMask, kNone}) {
        const std::string whole = mDir.file("whole.vdb");
        writeGrids(whole, {sphere(3.0f)}, compression);
        const std::string bytes = readBytes(whole);
        const std::string path = mDir.file("flipped.vdb");
        std::mt19937 rng(compression);
        std::vector<std::size_t> positions;
        for (std::size_t p = 0; p < std::min<std::size_t>(bytes.size(), 260); ++p)
            positions.push_back(p);
        std::uniform_int_distribution<std::size_t> anywhere(0, bytes.size() - 1);
        for (int n = 0; n < 60; ++n) positions.push_back(anywhere(rng));
        int refused = 0;
        for (const std::size_t p : positions) {
            std::string b = bytes;
            b[p] = static_cast<char>(b[p] ^ (1 << (p % 8)) ^ 0x40);
            test::writeFile(path, b);
            if (!loadsOrIsRefused(path)) ++refused;
            if (HasFailure()) FAIL() << "byte " << p;
        }
        EXPECT_GT(refused, 60) << compression;
    }
}

// Extreme 64-bit lengths wherever the file holds something that reads as one: the walker
// does its arithmetic on them without overflow (a fuzzer found -INT64_MIN taken as a raw
// block's size) and refuses them as input. Run under UndefinedBehaviorSanitizer in CI.
TEST_F(TestVdbLayout, ExtremeLengthsAreRefusedWithoutOverflow) {
    auto g = openvdb::FloatGrid::create(1.0f);
    g->setName("two voxels");
    g->tree().setValue(openvdb::Coord(1, 2, 3), -1.0f);
    g->tree().setValue(openvdb::Coord(9, 2, 3), -2.0f);
    for (const std::uint32_t compression : {kZip | kMask, kBlosc | kMask}) {
        const std::string whole = mDir.file("whole.vdb");
        writeGrids(whole, {g}, compression);
        const std::string bytes = readBytes(whole);
        const std::string path = mDir.file("extreme.vdb");
        int lengths = 0, refused = 0;
        for (std::size_t p = 0; p + 8 <= bytes.size(); ++p) {
            std::int64_t length = 0;
            std::memcpy(&length, &bytes[p], 8);
            if (length == 0 || length < -(1 << 20) || length > (1 << 20)) continue;
            ++lengths;
            for (const std::int64_t value : {std::numeric_limits<std::int64_t>::min(),
                                             std::numeric_limits<std::int64_t>::max()}) {
                std::string b = bytes;
                std::memcpy(&b[p], &value, 8);
                test::writeFile(path, b);
                try {
                    readVdbLayout(path);  // bytes the layout does not depend on
                } catch (const Error& e) {
                    ASSERT_EQ(e.kind(), ErrorKind::Input) << p << ": " << e.what();
                    ++refused;
                }
            }
        }
        EXPECT_GT(refused, lengths / 2) << compression;
    }
}

TEST_F(TestVdbLayout, VerifyFindsNonFiniteValuesAndBrokenZipBlocks) {
    auto g = sphere();
    g->tree().setValue(openvdb::Coord(6, 0, 0), std::numeric_limits<float>::quiet_NaN());
    const std::string nan = mDir.file("nan.vdb");
    writeGrids(nan, {g});
    const auto checks = verifyVdb(nan);
    ASSERT_EQ(checks.size(), 1u);
    ASSERT_EQ(checks[0].problems.size(), 1u);
    EXPECT_TRUE(contains(checks[0].problems[0], "1 values are NaN or Inf"));

    // A zip block's payload changed (the file ends with the last leaf's zlib stream, whose
    // last 4 bytes are its Adler-32): the sizes still fit, so only the checksum tells.
    // A last leaf of equal values, far out, so that the file ends in a zlib stream (a block
    // that zip does not shrink is stored raw).
    auto z = sphere();
    for (int i = 0; i < 512; ++i)
        z->tree().setValue(openvdb::Coord(40960 + (i >> 6), (i >> 3) & 7, i & 7), 1.0f);
    const std::string zip = mDir.file("zip.vdb");
    writeGrids(zip, {z}, kZip | kMask);
    ASSERT_NO_THROW(verifyVdb(zip));
    std::string bytes = readBytes(zip);
    bytes[bytes.size() - 2] = static_cast<char>(bytes[bytes.size() - 2] ^ 0x10);
    test::writeFile(zip, bytes);
    EXPECT_TRUE(contains(errorMessage([&] { verifyVdb(zip); }), "zip block"));

    const auto cli = test::runCli("info " + zip + " --verify");
    EXPECT_EQ(cli.exitCode, 3) << cli.output;
    const auto good = test::runCli("info " + mDir.file("nan.vdb") + " --verify");
    EXPECT_EQ(good.exitCode, 3) << good.output;
    EXPECT_TRUE(contains(good.output, "problem: 1 values are NaN or Inf")) << good.output;
    writeGrids(nan, {sphere()});
    const auto ok = test::runCli("info " + nan + " --verify");
    EXPECT_EQ(ok.exitCode, 0) << ok.output;
    EXPECT_TRUE(contains(ok.output, "verify: OK")) << ok.output;
}

// A damaged zip payload that the structure check cannot see (its sizes fit) is read when a
// leaf's values are: in parallel, from OpenVDB's delayed loading. Such a leaf is refused as
// input, and the grid it belonged to is destroyed cleanly: without the fresh buffer that
// loadDelayedLeaves gives such a leaf, this test crashes (the sanitized suite checks the
// frees).
TEST_F(TestVdbLayout, DamagedLeafPayloadsAreRefusedWhenTheValuesAreRead) {
    auto z = sphere();
    for (int i = 0; i < 512; ++i)  // a last leaf that zip shrinks, so the file ends in its stream
        z->tree().setValue(openvdb::Coord(40960 + (i >> 6), (i >> 3) & 7, i & 7), float(i % 7));
    const std::string zip = mDir.file("zip.vdb");
    writeGrids(zip, {z}, kZip | kMask);
    ASSERT_NO_THROW(loadVolume(zip));
    const std::string bytes = readBytes(zip);
    int refused = 0;
    for (std::size_t back = 6; back < 40; ++back) {
        std::string b = bytes;
        b[b.size() - back] = static_cast<char>(b[b.size() - back] ^ 0x5a);
        test::writeFile(zip, b);
        try {
            loadVolume(zip);
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), ErrorKind::Input);
            EXPECT_TRUE(contains(e.what(), "cannot read OpenVDB file")) << e.what();
            ++refused;
        }
    }
    EXPECT_GT(refused, 0);
}

// OpenVDB reads a tree with delayed loading by skipping each leaf's values by the sizes and
// codings of the grid's delayed-load record, not by the file's: a record that disagrees puts
// later leaves at wrong bytes, and their values were then decoded with whatever size was
// found there (fuzz_vdb: a 128 TB allocation). Every byte of the record flipped: the file is
// refused by the layout check, or it reads the same grid.
TEST_F(TestVdbLayout, ADelayedLoadRecordThatDisagreesWithTheLeavesIsRefused) {
    for (const std::uint32_t compression : {kBlosc | kMask, kZip | kMask}) {
        SCOPED_TRACE(compression);
        const std::string whole = mDir.file("whole.vdb");
        writeGrids(whole, {sphere(3.0f)}, compression);
        const Volume original = loadVolume(whole);
        const std::string bytes = readBytes(whole);
        const std::string type = "__delayedload";
        const std::size_t at = bytes.find(type);
        ASSERT_NE(at, std::string::npos);
        std::uint32_t size = 0;
        std::memcpy(&size, &bytes[at + type.size()], 4);
        const std::size_t begin = at + type.size() + 4, end = begin + size;
        ASSERT_LE(end, bytes.size());
        const std::string path = mDir.file("record.vdb");
        int refused = 0;
        for (std::size_t p = begin; p < end; ++p) {
            std::string b = bytes;
            b[p] = static_cast<char>(b[p] ^ 0x24);
            test::writeFile(path, b);
            try {
                const Volume v = loadVolume(path);
                EXPECT_TRUE(v.grid->tree().hasSameTopology(original.grid->tree())) << p;
                EXPECT_EQ(v.grid->tree().leafCount(), original.grid->tree().leafCount()) << p;
                for (auto leaf = original.grid->tree().cbeginLeaf(); leaf; ++leaf) {
                    const auto* other = v.grid->tree().probeConstLeaf(leaf->origin());
                    ASSERT_NE(other, nullptr) << p;
                    ASSERT_TRUE(std::equal(leaf->buffer().data(), leaf->buffer().data() + 512,
                                           other->buffer().data()))
                        << p;
                }
            } catch (const Error& e) {
                EXPECT_TRUE(contains(e.what(), "damaged OpenVDB file")) << p << ": " << e.what();
                ++refused;
            }
        }
        EXPECT_GT(refused, 0);
    }
}

// Issue 18, row 14: an all-NaN level set drew a surface between its masked band and its
// inside; doubles beyond float's range turned into Inf and were masked as missing.
TEST_F(TestVdbLayout, AllNanGridsAndDoublesBeyondFloatAreRefused) {
    auto g = sphere();
    for (auto it = g->beginValueOn(); it; ++it) it.setValue(std::nanf(""));
    const std::string nan = mDir.file("allnan.vdb");
    writeGrids(nan, {g});
    EXPECT_TRUE(contains(errorMessage([&] { loadVolume(nan); }), "are NaN or Inf"));

    auto d = openvdb::DoubleGrid::create(0.0);
    d->setName("huge");
    d->tree().setValue(openvdb::Coord(1), 1e300);
    d->tree().setValue(openvdb::Coord(2), 1.0);
    const std::string huge = mDir.file("huge.vdb");
    writeGrids(huge, {d});
    EXPECT_TRUE(contains(errorMessage([&] { loadVolume(huge); }), "beyond the float range"));
}

}  // namespace
}  // namespace vdbhatch
