// The stroke file: round trip within the stated quantization, and every corrupt or
// truncated file refused with a clear message; OBJ and PLY exports.
#include <gtest/gtest.h>
#include <vdbhatch/Version.h>
#include <vdbhatch/geometry/KernelChoice.h>
#include <vdbhatch/geometry/Shapes.h>
#include <vdbhatch/trace/Hatching.h>
#include <vdbhatch/trace/StrokeExport.h>
#include <vdbhatch/trace/StrokeFile.h>
#include <zlib.h>

#include <cmath>
#include <sstream>

#include "TestUtil.h"

using namespace vdbhatch;
using openvdb::Vec3d;
using test::contains;
using test::errorMessage;

namespace {

const StrokeSet& torusStrokes() {
    static const StrokeSet set = [] {
        const Shape torus = Shape::parse("torus");
        ShapeGridOptions g;
        g.halfWidth = 5.0;
        const Volume v{makeLevelSet(torus, g), "torus", Polarity::LevelSet};
        HatchOptions o;
        o.kernel = defaultKernel(v);
        o.trace = TraceOptions::forVolume(v);
        o.trace.maxSeeds = 800;
        return hatchVolume(v, 0.0, o);
    }();
    return set;
}

std::vector<unsigned char> encoded() { return encodeStrokeFile(torusStrokes()); }

std::string decodeError(std::vector<unsigned char> bytes) {
    return errorMessage([&] { decodeStrokeFile(bytes.data(), bytes.size(), "test.strokes"); });
}

/// Recomputes the trailing CRC so a test reaches the checks behind it.
void fixCrc(std::vector<unsigned char>& b) {
    const std::uint32_t crc = static_cast<std::uint32_t>(crc32_z(0L, b.data(), b.size() - 4));
    for (int i = 0; i < 4; ++i) b[b.size() - 4 + i] = static_cast<unsigned char>(crc >> (8 * i));
}

std::uint32_t headerBytes(const std::vector<unsigned char>& b) {
    return b[12] | (b[13] << 8) | (b[14] << 16) | (std::uint32_t(b[15]) << 24);
}

}  // namespace

TEST(TestStrokeFile, RoundTripWithinTheStatedQuantization) {
    const StrokeSet& a = torusStrokes();
    ASSERT_GT(a.strokes.size(), 500u);
    const std::vector<unsigned char> bytes = encodeStrokeFile(a);
    const StrokeSet b = decodeStrokeFile(bytes.data(), bytes.size(), "mem");
    ASSERT_EQ(b.strokes.size(), a.strokes.size());
    ASSERT_EQ(b.positions.size(), a.positions.size());
    EXPECT_EQ(b.source.gridName, "torus");
    EXPECT_EQ(b.source.iso, 0.0);
    EXPECT_EQ(b.source.polarity, Polarity::LevelSet);
    EXPECT_EQ(b.source.options, a.source.options);
    EXPECT_TRUE(contains(b.source.options, "\"kernel\":\"bspline-qi\""));
    // The header names the version that traced the strokes: the one --version prints.
    EXPECT_TRUE(contains(b.source.options, std::string("\"vdbhatch\":\"") + kVersion + "\""));
    EXPECT_EQ(b.source.indexBox, a.source.indexBox);
    EXPECT_EQ(b.source.indexToWorld, a.source.indexToWorld);
    EXPECT_EQ(b.crossCount(), a.crossCount());
    const openvdb::BBoxd box = a.bounds();
    const Vec3d quantum = (box.max() - box.min()) / 65535.0;
    double worstNormal = 0.0;
    for (std::size_t i = 0; i < a.positions.size(); ++i) {
        for (int k = 0; k < 3; ++k) {
            EXPECT_LE(std::abs(b.positions[i][k] - a.positions[i][k]), 0.5 * quantum[k] + 1e-9);
        }
        const double c = std::min(1.0, double(b.normals[i].dot(a.normals[i])));
        worstNormal = std::max(worstNormal, std::acos(c) * 180.0 / M_PI);
        EXPECT_LE(std::abs(b.texcoords[i] - a.texcoords[i]), 1.0 / 65535.0 + 1e-7);
    }
    EXPECT_LT(worstNormal, 0.12);
    for (std::size_t s = 0; s < a.strokes.size(); ++s) {
        EXPECT_EQ(b.strokes[s].first, a.strokes[s].first);
        EXPECT_EQ(b.strokes[s].count, a.strokes[s].count);
        EXPECT_EQ(b.strokes[s].kind, a.strokes[s].kind);
        EXPECT_EQ(b.strokes[s].closed, a.strokes[s].closed);
        // The stored cone holds the stored normals.
        for (std::uint32_t i = 0; i < b.strokes[s].count; ++i) {
            EXPECT_TRUE(b.strokes[s].cone.contains(b.normals[b.strokes[s].first + i]));
        }
    }
}

TEST(TestStrokeFile, StrokesTooWideForSixteenBitsAreRefusedNotCollapsed) {
    // Issue 18, row 8: a torus and a copy 3e8 voxels away were written with exit 0, their
    // points on two distinct x values. Half the strokes move that far: refused, naming the
    // span and the limit. Moved to span 8100 voxels (under 65535 / 8), every point keeps 1/16
    // voxel (the torus's voxels are 1 unit).
    const StrokeSet& torus = torusStrokes();
    const std::size_t moved = torus.strokes[torus.strokes.size() / 2].first;
    auto movedApart = [&](double dx) {
        StrokeSet set = torus;
        for (std::size_t i = moved; i < set.positions.size(); ++i) set.positions[i][0] += dx;
        return set;
    };
    const std::string why = errorMessage([&] { encodeStrokeFile(movedApart(3e8)); });
    EXPECT_TRUE(contains(why, "span 300000")) << why;
    EXPECT_TRUE(contains(why, "voxels along x")) << why;
    EXPECT_TRUE(contains(why, "8191")) << why;
    const openvdb::BBoxd box = torus.bounds();
    const StrokeSet wide = movedApart(8100.0 - (box.max()[0] - box.min()[0]));
    const std::vector<unsigned char> bytes = encodeStrokeFile(wide);
    const StrokeSet back = decodeStrokeFile(bytes.data(), bytes.size(), "mem");
    ASSERT_EQ(back.positions.size(), wide.positions.size());
    double worst = 0.0;
    for (std::size_t i = 0; i < wide.positions.size(); ++i) {
        for (int k = 0; k < 3; ++k) {
            worst = std::max(worst, std::abs(back.positions[i][k] - wide.positions[i][k]));
        }
    }
    EXPECT_LE(worst, 1.0 / 16.0);
}

TEST(TestStrokeFile, EmptySetRoundTrips) {
    StrokeSet empty;
    empty.source.gridName = "nothing";
    const auto bytes = encodeStrokeFile(empty);
    const StrokeSet back = decodeStrokeFile(bytes.data(), bytes.size(), "mem");
    EXPECT_TRUE(back.strokes.empty());
    EXPECT_TRUE(back.positions.empty());
    EXPECT_EQ(back.source.gridName, "nothing");
}

TEST(TestStrokeFile, TruncatedFilesAreRefused) {
    const auto bytes = encoded();
    for (std::size_t size :
         {std::size_t(0), std::size_t(7), std::size_t(100), std::size_t(267),
          std::size_t(headerBytes(bytes) + 10), bytes.size() / 2, bytes.size() - 1}) {
        const std::vector<unsigned char> cut(bytes.begin(), bytes.begin() + size);
        const std::string m = decodeError(cut);
        EXPECT_TRUE(contains(m, "test.strokes")) << m;
        if (size >= 8) {
            EXPECT_TRUE(contains(m, "truncated")) << size << ": " << m;
        }
    }
    auto longer = bytes;
    longer.push_back(0);
    EXPECT_TRUE(contains(decodeError(longer), "trailing bytes"));
}

namespace {

/// Where the kind table starts: after the fixed header, the grid name and the options.
std::size_t kindTableAt(const std::vector<unsigned char>& b) {
    auto u32 = [&](std::size_t at) {
        return b[at] | (b[at + 1] << 8) | (b[at + 2] << 16) | (std::uint32_t(b[at + 3]) << 24);
    };
    return 264 + u32(256) + u32(260);
}

}  // namespace

TEST(TestStrokeFile, TheKindTableNamesEveryCode) {
    const auto b = encoded();
    EXPECT_EQ(b[8], 2);
    const std::string table(b.begin() + long(kindTableAt(b)),
                            b.begin() + long(kindTableAt(b)) + b[52]);
    EXPECT_EQ(table, "hatch\ncross\nsilhouette\nridge\nvalley\nsuggestive\n");
}

TEST(TestStrokeFile, VersionOneFilesStillRead) {
    // A version 1 file is a version 2 file without the kind table (its length field was
    // reserved, 0): the table's bytes stay behind as header padding, which readers skip.
    auto b = encoded();
    b[8] = 1;
    for (int i = 52; i < 56; ++i) b[std::size_t(i)] = 0;
    fixCrc(b);
    const StrokeSet set = decodeStrokeFile(b.data(), b.size(), "old.strokes");
    const StrokeSet& now = torusStrokes();
    ASSERT_EQ(set.strokes.size(), now.strokes.size());
    for (std::size_t i = 0; i < set.strokes.size(); ++i)
        EXPECT_EQ(set.strokes[i].kind, now.strokes[i].kind);
    EXPECT_GT(set.crossCount(), 0u);
    // Version 1 knew only hatches (0) and cross-hatches (1).
    b[headerBytes(b) + 6] = 3;
    fixCrc(b);
    EXPECT_TRUE(contains(decodeError(b), "unknown kind"));
}

TEST(TestStrokeFile, CodesAreReadThroughTheFilesKindTable) {
    // A writer whose code 0 is "ridge" (same length as "hatch"): its code-0 strokes are ridges
    // here, whatever this build's codes are.
    auto b = encoded();
    const std::size_t at = kindTableAt(b);
    const std::string ridge = "ridge";
    std::copy(ridge.begin(), ridge.end(), b.begin() + long(at));
    fixCrc(b);
    // The cross-hatch count in the header still matches: only hatches were renamed.
    const StrokeSet set = decodeStrokeFile(b.data(), b.size(), "renamed.strokes");
    std::size_t ridges = 0;
    for (const Stroke& s : set.strokes) ridges += s.kind == LineKind::Ridge ? 1 : 0;
    EXPECT_EQ(ridges, torusStrokes().strokes.size() - torusStrokes().crossCount());
    // A name this build does not know makes its strokes unreadable, with a message.
    const std::string other = "xyzzy";
    std::copy(other.begin(), other.end(), b.begin() + long(at));
    fixCrc(b);
    EXPECT_TRUE(contains(decodeError(b), "unknown kind"));
}

TEST(TestStrokeFile, CorruptFilesAreRefused) {
    const auto good = encoded();
    {
        auto b = good;
        b[0] = 'X';
        EXPECT_TRUE(contains(decodeError(b), "not a vdbhatch stroke file"));
    }
    {
        auto b = good;
        b[8] = 3;
        EXPECT_TRUE(contains(decodeError(b), "version 3"));
    }
    {
        auto b = good;
        b[b.size() / 2] ^= 0x40;  // a flipped bit in the point data
        EXPECT_TRUE(contains(decodeError(b), "checksum"));
    }
    {
        auto b = good;
        b[16] += 1;  // one stroke more than there is room for
        EXPECT_TRUE(contains(decodeError(b), "truncated"));
    }
    {
        auto b = good;  // header size not a multiple of 8
        b[12] += 1;
        fixCrc(b);
        EXPECT_TRUE(contains(decodeError(b), "corrupt header"));
    }
    {
        auto b = good;  // polarity 7
        b[48] = 7;
        fixCrc(b);
        EXPECT_TRUE(contains(decodeError(b), "polarity"));
    }
    {
        auto b = good;  // the second stroke starts past its place
        const std::size_t at = headerBytes(b) + 16;
        b[at] += 1;
        fixCrc(b);
        EXPECT_TRUE(contains(decodeError(b), "stroke 1 has points out of range"));
    }
    {
        auto b = good;  // a kind that does not exist
        b[headerBytes(b) + 6] = 9;
        fixCrc(b);
        EXPECT_TRUE(contains(decodeError(b), "unknown kind"));
    }
    {
        auto b = good;  // cross-hatch count off by one
        b[32] += 1;
        fixCrc(b);
        EXPECT_TRUE(contains(decodeError(b), "cross-hatch count"));
    }
    {
        auto b = good;  // a NaN iso-value
        for (int i = 0; i < 8; ++i) b[40 + i] = 0xff;
        fixCrc(b);
        EXPECT_TRUE(contains(decodeError(b), "non-finite"));
    }
}

TEST(TestStrokeFile, MissingFileIsAnInputError) {
    const std::string m = errorMessage([] { readStrokeFile("/nonexistent/x.strokes"); });
    EXPECT_TRUE(contains(m, "cannot open"));
}

TEST(TestStrokeFile, ObjHasOneLinePerStrokeInOrder) {
    const StrokeSet& set = torusStrokes();
    std::ostringstream out;
    writeObj(out, set);
    std::istringstream in(out.str());
    std::string line;
    std::size_t vertices = 0, lines = 0, expectedNext = 1;
    while (std::getline(in, line)) {
        if (line.rfind("v ", 0) == 0) ++vertices;
        if (line.rfind("l ", 0) != 0) continue;
        std::istringstream l(line.substr(2));
        const Stroke& s = set.strokes[lines++];
        std::size_t index, count = 0;
        while (l >> index) {
            if (count < s.count) {
                EXPECT_EQ(index, expectedNext++);
            }
            ++count;
        }
        EXPECT_EQ(count, s.count + (s.closed ? 1 : 0));
    }
    EXPECT_EQ(vertices, set.positions.size());
    EXPECT_EQ(lines, set.strokes.size());
}

TEST(TestStrokeFile, PlyHeaderMatchesItsBody) {
    const StrokeSet& set = torusStrokes();
    std::ostringstream out;
    writePly(out, set);
    const std::string s = out.str();
    const std::size_t end = s.find("end_header\n");
    ASSERT_NE(end, std::string::npos);
    std::size_t edges = 0;
    for (const Stroke& st : set.strokes) edges += st.count - 1 + (st.closed ? 1 : 0);
    EXPECT_TRUE(
        contains(s.substr(0, end), "element vertex " + std::to_string(set.positions.size())));
    EXPECT_TRUE(contains(s.substr(0, end), "element edge " + std::to_string(edges)));
    // Per vertex x y z nx ny nz s (float) and the line kind's code (uchar).
    EXPECT_TRUE(contains(s.substr(0, end), "property uchar kind\n"));
    EXPECT_EQ(s.size() - end - 11, set.positions.size() * 29 + edges * 8);
}
