// NRRD reading and writing: hand-written headers for every encoding, sample type, byte order
// and way of giving the geometry, round trips through writeNrrd, and the malformed files a
// user may hand us, each refused as an input error that names the file.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/io/Nrrd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "TestUtil.h"

namespace vdbhatch {
namespace {

using test::contains;
using test::encode;
using test::errorMessage;

/// A gzip stream (RFC 1952, as NRRD's `encoding: gzip` holds) of @a data, made by the gzip
/// program so the test needs no zlib of its own. `-n` keeps the header at its 10 bytes.
std::string gzip(const std::string& data) {
    test::TempDir dir;
    const std::string in = dir.file("data");
    test::writeFile(in, data);
    const std::string cmd = "gzip -n -9 -c '" + in + "' > '" + in + ".gz'";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
    std::ifstream gz(in + ".gz", std::ios::binary);
    std::ostringstream ss;
    ss << gz.rdbuf();
    return ss.str();
}

/// A NRRD header (magic, fields, blank line) from "key: value" lines.
std::string header(const std::vector<std::string>& fields) {
    std::string h = "NRRD0004\n";
    for (const auto& f : fields) h += f + "\n";
    return h + "\n";
}

class TestNrrd : public ::testing::Test {
protected:
    std::string write(const std::string& name, const std::string& bytes) {
        const std::string path = mDir.file(name);
        test::writeFile(path, bytes);
        return path;
    }

    /// Expects readNrrd(@a path) to fail as an input error naming @a path and saying @a why.
    void expectRefused(const std::string& path, const std::string& why) {
        const std::string msg = errorMessage([&] { readNrrd(path); });
        EXPECT_TRUE(contains(msg, path));
        EXPECT_TRUE(contains(msg, why));
    }

    test::TempDir mDir;
};

/// 3 x 2 x 2 samples 0..11, x fastest.
std::vector<std::uint8_t> ramp12() {
    std::vector<std::uint8_t> v(12);
    for (int i = 0; i < 12; ++i) v[i] = static_cast<std::uint8_t>(i * 20);
    return v;
}

void expectRamp12(const DenseVolume& vol) {
    EXPECT_EQ(vol.dims, (std::array<std::size_t, 3>{3, 2, 2}));
    ASSERT_EQ(vol.values.size(), 12u);
    for (std::size_t k = 0; k < 2; ++k)
        for (std::size_t j = 0; j < 2; ++j)
            for (std::size_t i = 0; i < 3; ++i)
                EXPECT_EQ(vol.at(i, j, k), float((i + 3 * j + 6 * k) * 20)) << i << j << k;
}

TEST_F(TestNrrd, ReadsRawUCharWithSpacings) {
    const auto path = write("a.nrrd", header({"type: uchar", "dimension: 3", "sizes: 3 2 2",
                                              "spacings: 0.5 1 2.25", "encoding: raw"}) +
                                          encode(ramp12(), Endian::Little));
    const DenseVolume vol = readNrrd(path);
    expectRamp12(vol);
    EXPECT_EQ(vol.spacing, (std::array<double, 3>{0.5, 1.0, 2.25}));
    EXPECT_EQ(vol.origin, (std::array<double, 3>{0.0, 0.0, 0.0}));
}

TEST_F(TestNrrd, ReadsGzipUnsignedChar) {
    const auto path = write(
        "a.nrrd", header({"# a comment", "content: test", "type: unsigned char", "dimension: 3",
                          "sizes: 3 2 2", "spacings: 1 1 1", "encoding: gzip"}) +
                      gzip(encode(ramp12(), Endian::Little)));
    expectRamp12(readNrrd(path));
}

TEST_F(TestNrrd, ReadsShortInBothByteOrders) {
    const std::vector<std::int16_t> v = {-32768, -300, -1, 0, 1, 1234, 32767, 7};
    for (Endian e : {Endian::Little, Endian::Big}) {
        const std::string endian = e == Endian::Big ? "endian: big" : "endian: little";
        const auto path =
            write("s.nrrd",
                  header({"type: short", "dimension: 3", "sizes: 2 2 2", endian, "encoding: raw"}) +
                      encode(v, e));
        const DenseVolume vol = readNrrd(path);
        ASSERT_EQ(vol.values.size(), v.size());
        for (std::size_t i = 0; i < v.size(); ++i) EXPECT_EQ(vol.values[i], float(v[i])) << endian;
    }
}

TEST_F(TestNrrd, ReadsUnsignedShortInBothByteOrdersGzipped) {
    const std::vector<std::uint16_t> v = {0, 1, 255, 256, 40000, 65535, 513, 1027};
    for (Endian e : {Endian::Little, Endian::Big}) {
        const std::string endian = e == Endian::Big ? "endian: big" : "endian: little";
        const auto path = write("u.nrrd", header({"type: ushort", "dimension: 3", "sizes: 2 4 1",
                                                  endian, "encoding: gzip"}) +
                                              gzip(encode(v, e)));
        const DenseVolume vol = readNrrd(path);
        EXPECT_EQ(vol.dims, (std::array<std::size_t, 3>{2, 4, 1}));
        ASSERT_EQ(vol.values.size(), v.size());
        for (std::size_t i = 0; i < v.size(); ++i) EXPECT_EQ(vol.values[i], float(v[i])) << endian;
    }
}

TEST_F(TestNrrd, ReadsFloatInBothByteOrders) {
    const std::vector<float> v = {-1.5f, 0.0f, 3.25e-7f, 1e30f, -0.0f, 42.125f, 1.0f / 3.0f, 9.0f};
    for (Endian e : {Endian::Little, Endian::Big}) {
        const std::string endian = e == Endian::Big ? "endian: big" : "endian: little";
        const auto path =
            write("f.nrrd",
                  header({"type: float", "dimension: 3", "sizes: 1 2 4", endian, "encoding: raw"}) +
                      encode(v, e));
        const DenseVolume vol = readNrrd(path);
        EXPECT_EQ(vol.dims, (std::array<std::size_t, 3>{1, 2, 4}));
        ASSERT_EQ(vol.values.size(), v.size());
        for (std::size_t i = 0; i < v.size(); ++i) EXPECT_EQ(vol.values[i], v[i]) << endian;
    }
}

TEST_F(TestNrrd, ReadsDoubleInBothByteOrdersGzipped) {
    const std::vector<double> v = {-2.5, 0.125, 1e10, -7.0, 0.1, 3.0, 1e-3, 65536.5};
    for (Endian e : {Endian::Little, Endian::Big}) {
        const std::string endian = e == Endian::Big ? "endian: big" : "endian: little";
        const auto path = write("d.nrrd", header({"type: double", "dimension: 3", "sizes: 2 2 2",
                                                  endian, "encoding: gzip"}) +
                                              gzip(encode(v, e)));
        const DenseVolume vol = readNrrd(path);
        ASSERT_EQ(vol.values.size(), v.size());
        for (std::size_t i = 0; i < v.size(); ++i) {
            EXPECT_EQ(vol.values[i], static_cast<float>(v[i])) << endian;
        }
    }
}

TEST_F(TestNrrd, SpaceDirectionsAndOriginGiveSpacingAndOrigin) {
    const auto path =
        write("a.nrrd", header({"type: uchar", "dimension: 3", "space dimension: 3", "sizes: 3 2 2",
                                "space directions: (0.5,0,0) (0, 0.25, 0) (0,0,2)",
                                "space origin: (1.5,-2,3.75)", "encoding: raw"}) +
                            encode(ramp12(), Endian::Little));
    const DenseVolume vol = readNrrd(path);
    expectRamp12(vol);
    EXPECT_EQ(vol.spacing, (std::array<double, 3>{0.5, 0.25, 2.0}));
    EXPECT_EQ(vol.origin, (std::array<double, 3>{1.5, -2.0, 3.75}));
}

TEST_F(TestNrrd, DetachedHeaderReadsItsDataFile) {
    write("data.raw", encode(ramp12(), Endian::Little));
    const auto relative = write("rel.nhdr",
                                "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 3 2 2\n"
                                "spacings: 2 2 2\nencoding: raw\ndata file: data.raw\n");
    const DenseVolume vol = readNrrd(relative);
    expectRamp12(vol);
    EXPECT_EQ(vol.spacing, (std::array<double, 3>{2.0, 2.0, 2.0}));

    write("data.raw.gz", gzip(encode(ramp12(), Endian::Little)));
    const auto absolute =
        write("abs.nhdr", header({"type: uchar", "dimension: 3", "sizes: 3 2 2", "encoding: gzip",
                                  "data file: " + mDir.file("data.raw.gz")}));
    expectRamp12(readNrrd(absolute));
}

TEST_F(TestNrrd, DetachedHeaderWithMissingDataFileNamesBoth) {
    const auto path = write("a.nhdr", header({"type: uchar", "dimension: 3", "sizes: 3 2 2",
                                              "encoding: raw", "data file: nowhere.raw"}));
    const std::string msg = errorMessage([&] { readNrrd(path); });
    EXPECT_TRUE(contains(msg, path));
    EXPECT_TRUE(contains(msg, "nowhere.raw"));
}

TEST_F(TestNrrd, ReadsHeadersWithCrLfLineEnds) {
    const auto path = write("crlf.nrrd",
                            "NRRD0005\r\ntype: uchar\r\ndimension: 3\r\nsizes: 3 2 2\r\n"
                            "spacings: 1 2 3\r\nkey:=value\r\nencoding: raw\r\n\r\n" +
                                encode(ramp12(), Endian::Little));
    const DenseVolume vol = readNrrd(path);
    expectRamp12(vol);
    EXPECT_EQ(vol.spacing, (std::array<double, 3>{1.0, 2.0, 3.0}));
}

TEST_F(TestNrrd, ByteSkipOfRawData) {
    const std::string data = encode(ramp12(), Endian::Little);
    write("skip.raw", "JUNK!" + data);
    expectRamp12(readNrrd(
        write("skip.nhdr", header({"type: uchar", "dimension: 3", "sizes: 3 2 2", "encoding: raw",
                                   "byte skip: 5", "data file: skip.raw"}))));
    // -1: the data are the last bytes of the file.
    write("tail.raw", "a preamble of any length" + data);
    expectRamp12(readNrrd(
        write("tail.nhdr", header({"type: uchar", "dimension: 3", "sizes: 3 2 2", "encoding: raw",
                                   "byte skip: -1", "data file: tail.raw"}))));
    expectRefused(write("past.nrrd", header({"type: uchar", "dimension: 3", "sizes: 3 2 2",
                                             "encoding: raw", "byte skip: 2"}) +
                                         data),
                  "truncated");
}

// Teem (nrrd/encodingGzip.c) skips `byte skip` bytes of the decompressed stream, so a gzip
// data file written with a preamble inside the compressed data reads with its byte skip. The
// reader skips bytes of the compressed payload instead and reports corrupt gzip data.
TEST_F(TestNrrd, ByteSkipOfGzipDataCountsDecompressedBytes) {
    write("skip.raw.gz", gzip("JUNK!" + encode(ramp12(), Endian::Little)));
    expectRamp12(readNrrd(
        write("skip.nhdr", header({"type: uchar", "dimension: 3", "sizes: 3 2 2", "encoding: gzip",
                                   "byte skip: 5", "data file: skip.raw.gz"}))));
}

TEST_F(TestNrrd, RoundTripsFloat) {
    DenseVolume in;
    in.dims = {5, 3, 2};
    in.spacing = {0.1, 0.7, 1.0 / 3.0};
    in.origin = {-12.3456789, 0.0, 1e-5};
    for (std::size_t i = 0; i < in.voxelCount(); ++i) in.values.push_back(float(i) * 0.37f - 4.f);
    const std::string path = mDir.file("rt.nrrd");
    writeNrrd(path, in);
    const DenseVolume out = readNrrd(path);
    EXPECT_EQ(out.dims, in.dims);
    EXPECT_EQ(out.spacing, in.spacing);
    EXPECT_EQ(out.origin, in.origin);
    EXPECT_EQ(out.values, in.values);
}

TEST_F(TestNrrd, RoundTripsUInt8RoundingAndClamping) {
    DenseVolume in;
    in.dims = {4, 2, 1};
    in.spacing = {1.0, 0.75, 1.0};
    in.values = {-5.0f, 0.4f, 0.6f, 127.4f, 127.6f, 254.9f, 300.0f, 1e9f};
    const std::string path = mDir.file("rt8.nrrd");
    writeNrrd(path, in, true);
    const DenseVolume out = readNrrd(path);
    EXPECT_EQ(out.dims, in.dims);
    EXPECT_EQ(out.spacing, in.spacing);
    EXPECT_EQ(out.values, (std::vector<float>{0, 0, 1, 127, 128, 255, 255, 255}));
    // One byte per voxel after the header.
    std::ifstream f(path, std::ios::binary | std::ios::ate);
    std::ifstream h(path, std::ios::binary);
    std::string line;
    std::size_t headerBytes = 0;
    while (std::getline(h, line)) {
        headerBytes += line.size() + 1;
        if (line.empty()) break;
    }
    EXPECT_EQ(static_cast<std::size_t>(f.tellg()), headerBytes + 8);
}

TEST_F(TestNrrd, WriteIntoMissingDirectoryIsAnOutputError) {
    DenseVolume in;
    in.dims = {1, 1, 1};
    in.values = {1.0f};
    const std::string path = mDir.file("missing/out.nrrd");
    const std::string msg = errorMessage([&] { writeNrrd(path, in); }, ErrorKind::Output);
    EXPECT_TRUE(contains(msg, path));
    EXPECT_FALSE(test::fileExists(path));
}

TEST_F(TestNrrd, MissingFile) { expectRefused(mDir.file("absent.nrrd"), "cannot open"); }

TEST_F(TestNrrd, NoMagic) {
    expectRefused(write("a.nrrd", "type: uchar\ndimension: 3\nsizes: 1 1 1\n\n\x01"), "magic");
    expectRefused(write("empty.nrrd", ""), "magic");
}

TEST_F(TestNrrd, TruncatedRawData) {
    const std::string data = encode(ramp12(), Endian::Little);
    expectRefused(
        write("a.nrrd", header({"type: uchar", "dimension: 3", "sizes: 3 2 2", "encoding: raw"}) +
                            data.substr(0, 11)),
        "truncated");
    const std::vector<float> f(12, 1.0f);
    expectRefused(write("f.nrrd", header({"type: float", "dimension: 3", "sizes: 3 2 2",
                                          "endian: little", "encoding: raw"}) +
                                      encode(f, Endian::Little).substr(0, 47)),
                  "truncated");
    expectRefused(write("nodata.nrrd",
                        header({"type: uchar", "dimension: 3", "sizes: 3 2 2", "encoding: raw"})),
                  "truncated");
}

/// 16 x 8 x 4 shorts with little repetition, so the gzip stream has several parts to cut.
std::string shortPayload() {
    std::vector<std::int16_t> v(16 * 8 * 4);
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = static_cast<std::int16_t>(i * i * 31 + 7);
    return encode(v, Endian::Little);
}

std::string shortHeader() {
    return header(
        {"type: short", "dimension: 3", "sizes: 16 8 4", "endian: little", "encoding: gzip"});
}

TEST_F(TestNrrd, TruncatedGzipData) {
    const std::string z = gzip(shortPayload());
    ASSERT_GT(z.size(), 40u);
    expectRefused(write("a.nrrd", shortHeader() + z.substr(0, z.size() / 2)), "truncated");
    expectRefused(write("b.nrrd", shortHeader() + z.substr(0, 10)), "truncated");
    expectRefused(write("c.nrrd", shortHeader()), "gzip");
}

TEST_F(TestNrrd, CorruptGzipData) {
    std::string z = gzip(shortPayload());
    // The first deflate block header follows the 10-byte gzip header: 0xFF makes its block
    // type 3, which RFC 1951 reserves.
    z[10] = static_cast<char>(0xFF);
    expectRefused(write("a.nrrd", shortHeader() + z), "corrupt");
    expectRefused(write("b.nrrd", shortHeader() + std::string(300, 'x')), "gzip");
}

// A gzip stream whose CRC-32 trailer does not match its data, or whose 8-byte trailer is cut
// off, is damaged: RFC 1952 makes the CRC the check that the data is what was written.
TEST_F(TestNrrd, GzipWithBadChecksumOrMissingTrailer) {
    std::string z = gzip(shortPayload());
    std::string badCrc = z;
    badCrc[badCrc.size() - 8] = static_cast<char>(badCrc[badCrc.size() - 8] ^ 0x55);
    expectRefused(write("crc.nrrd", shortHeader() + badCrc), "gzip");
    expectRefused(write("trailer.nrrd", shortHeader() + z.substr(0, z.size() - 8)), "gzip");
}

TEST_F(TestNrrd, AbsurdSizesAreRefusedBeforeAllocating) {
    for (const std::string enc : {"raw", "gzip"}) {
        const std::string body = enc == "raw" ? std::string(16, '\0') : gzip(std::string(16, '\0'));
        const auto path = write("big-" + enc + ".nrrd",
                                header({"type: uchar", "dimension: 3",
                                        "sizes: 100000 100000 100000", "encoding: " + enc}) +
                                    body);
        expectRefused(path, "exceed");
    }
    expectRefused(write("huge.nrrd", header({"type: uchar", "dimension: 3",
                                             "sizes: 99999999999999999999 1 1", "encoding: raw"})),
                  "sizes");
    expectRefused(write("zero.nrrd",
                        header({"type: uchar", "dimension: 3", "sizes: 4 0 4", "encoding: raw"})),
                  "zero");
    expectRefused(write("neg.nrrd",
                        header({"type: uchar", "dimension: 3", "sizes: 4 -1 4", "encoding: raw"})),
                  "sizes");
}

/// Limits this process's address space to what it maps now plus @a extra bytes.
void limitAddressSpace(std::size_t extra) {
    std::ifstream statm("/proc/self/statm");
    std::size_t pages = 0;
    statm >> pages;
    const std::size_t now = pages * static_cast<std::size_t>(::sysconf(_SC_PAGESIZE));
    const rlimit limit{now + extra, now + extra};
    ::setrlimit(RLIMIT_AS, &limit);
}

// Sizes within kMaxVoxels but far beyond what a tiny gzip payload holds (1024^3 floats, 4 GiB)
// must be refused as truncated data, not by allocating the whole volume first: such a file
// makes `vdb_hatch info` allocate gigabytes, or fail with "internal error" (exit 5) instead
// of an input error (exit 3) once the allocation is refused.
TEST_F(TestNrrd, HugeSizesWithTinyGzipPayloadDoNotAllocate) {
    const auto path =
        write("bomb.nrrd", header({"type: float", "dimension: 3", "sizes: 1024 1024 1024",
                                   "endian: little", "encoding: gzip"}) +
                               gzip(std::string(64, '\0')));
    GTEST_FLAG_SET(death_test_style, "threadsafe");
    EXPECT_EXIT(
        {
            limitAddressSpace(std::size_t(1) << 30);
            int code = 1;
            try {
                readNrrd(path);
            } catch (const Error& e) {
                code = e.kind() == ErrorKind::Input ? 0 : 2;
            } catch (const std::bad_alloc&) {
                code = 3;
            }
            std::filesystem::remove_all(mDir.path());  // the child's own directory
            std::_Exit(code);
        },
        ::testing::ExitedWithCode(0), "");
}

TEST_F(TestNrrd, DimensionOtherThanThree) {
    expectRefused(
        write("d2.nrrd", header({"type: uchar", "dimension: 2", "sizes: 3 4", "encoding: raw"}) +
                             std::string(12, '\0')),
        "dimension 2");
    expectRefused(write("d4.nrrd",
                        header({"type: uchar", "dimension: 4", "sizes: 3 2 2 2", "encoding: raw"}) +
                            std::string(24, '\0')),
                  "dimension 4");
    expectRefused(write("s4.nrrd",
                        header({"type: uchar", "dimension: 3", "sizes: 3 2 2 2", "encoding: raw"}) +
                            std::string(24, '\0')),
                  "sizes");
    expectRefused(
        write("s2.nrrd", header({"type: uchar", "dimension: 3", "sizes: 3 2", "encoding: raw"}) +
                             std::string(6, '\0')),
        "sizes");
}

TEST_F(TestNrrd, UnsupportedTypes) {
    for (const std::string type :
         {"long long", "int64", "unsigned long long", "uint64", "block", "half", "float16"}) {
        const auto path = write("t.nrrd", header({"type: " + type, "dimension: 3", "sizes: 1 1 1",
                                                  "endian: little", "encoding: raw"}) +
                                              std::string(8, '\0'));
        expectRefused(path, "'" + type + "'");
    }
}

TEST_F(TestNrrd, UnsupportedEncodingsAndLayouts) {
    const std::string data(12, '\0');
    const std::vector<std::string> base = {"type: uchar", "dimension: 3", "sizes: 3 2 2"};
    auto with = [&](const std::vector<std::string>& more) {
        auto f = base;
        f.insert(f.end(), more.begin(), more.end());
        return header(f) + data;
    };
    expectRefused(write("hex.nrrd", with({"encoding: hex"})), "encoding");
    expectRefused(write("bz2.nrrd", with({"encoding: bzip2"})), "encoding");
    expectRefused(write("endian.nrrd", with({"endian: middle", "encoding: raw"})), "endian");
    expectRefused(write("list.nhdr", with({"encoding: raw", "data file: LIST"})), "multi-file");
    expectRefused(write("line.nrrd", with({"encoding: raw", "line skip: 2"})), "line skip");
    expectRefused(write("bad.nrrd", "NRRD0004\ntype uchar\n\n"), "malformed");
}

TEST_F(TestNrrd, NonAxisAlignedSpaceDirections) {
    expectRefused(
        write("a.nrrd", header({"type: uchar", "dimension: 3", "sizes: 3 2 2",
                                "space directions: (1,0.1,0) (0,1,0) (0,0,1)", "encoding: raw"}) +
                            encode(ramp12(), Endian::Little)),
        "axis-aligned");
    expectRefused(write("b.nrrd", header({"type: uchar", "dimension: 3", "sizes: 3 2 2",
                                          "space directions: (0.7,0.7,0) (-0.7,0.7,0) (0,0,1)",
                                          "encoding: raw"}) +
                                      encode(ramp12(), Endian::Little)),
                  "axis-aligned");
    expectRefused(
        write("c.nrrd", header({"type: uchar", "dimension: 3", "sizes: 3 2 2",
                                "space directions: none (0,1,0) (0,0,1)", "encoding: raw"}) +
                            encode(ramp12(), Endian::Little)),
        "space directions");
}

TEST_F(TestNrrd, ZeroOrNonFiniteSpacing) {
    const std::string data = encode(ramp12(), Endian::Little);
    expectRefused(write("a.nrrd", header({"type: uchar", "dimension: 3", "sizes: 3 2 2",
                                          "spacings: 1 0 1", "encoding: raw"}) +
                                      data),
                  "zero");
    expectRefused(
        write("b.nrrd", header({"type: uchar", "dimension: 3", "sizes: 3 2 2",
                                "space directions: (1,0,0) (0,1,0) (0,0,0)", "encoding: raw"}) +
                            data),
        "zero");
    expectRefused(write("c.nrrd", header({"type: uchar", "dimension: 3", "sizes: 3 2 2",
                                          "spacings: 1 nan 1", "encoding: raw"}) +
                                      data),
                  "spacings");
    expectRefused(write("d.nrrd", header({"type: uchar", "dimension: 3", "sizes: 3 2 2",
                                          "spacings: 1 1", "encoding: raw"}) +
                                      data),
                  "spacings");
}

TEST_F(TestNrrd, MissingFields) {
    const std::string data(24, '\0');
    const std::vector<std::string> all = {"type: short", "dimension: 3", "sizes: 3 2 2",
                                          "endian: little", "encoding: raw"};
    for (std::size_t drop = 0; drop < all.size(); ++drop) {
        std::vector<std::string> fields;
        for (std::size_t i = 0; i < all.size(); ++i) {
            if (i != drop) fields.push_back(all[i]);
        }
        const std::string key = all[drop].substr(0, all[drop].find(':'));
        SCOPED_TRACE("without " + key);
        expectRefused(write("m.nrrd", header(fields) + data), "'" + key + "'");
    }
    // One-byte samples need no endian.
    const auto path =
        write("u8.nrrd", header({"type: uchar", "dimension: 3", "sizes: 3 2 2", "encoding: raw"}) +
                             encode(ramp12(), Endian::Little));
    expectRamp12(readNrrd(path));
}

}  // namespace
}  // namespace vdbhatch

namespace vdbhatch {
namespace {

// Arrays of any shape (probe points and tables) through the same header and payload code.

TEST_F(TestNrrd, ArraysOfAnyShapeReadAsDoubles) {
    const std::vector<double> points = {0.1, -2.5, 1e-300, 3.0, 4.0, 5.0};
    const auto path = write("p.nrrd", header({"type: double", "dimension: 2", "sizes: 3 2",
                                              "endian: big", "encoding: raw"}) +
                                          encode(points, Endian::Big));
    const NrrdArray a = readNrrdArray(path);
    EXPECT_EQ(a.sizes, (std::vector<std::size_t>{3, 2}));
    EXPECT_EQ(a.values, points);  // exact: no float in between

    write("p.raw.gz", gzip(encode(ramp12(), Endian::Little)));
    const NrrdArray g =
        readNrrdArray(write("g.nhdr", header({"type: uchar", "dimension: 1", "sizes: 12",
                                              "encoding: gzip", "data file: p.raw.gz"})));
    ASSERT_EQ(g.values.size(), 12u);
    EXPECT_EQ(g.values[11], 220.0);
}

TEST_F(TestNrrd, ArraysWithBadShapesAreRefused) {
    const std::string data = encode(ramp12(), Endian::Little);
    for (const auto& [sizes, why] : std::vector<std::pair<std::string, std::string>>{
             {"dimension: 0\nsizes: 12", "dimension 0"},
             {"dimension: three\nsizes: 12", "dimension three is not supported"},
             {"dimension: 17\nsizes: 12", "dimension 17"},
             {"dimension: 2\nsizes: 12", "needs 2 entries"},
             {"dimension: 2\nsizes: 12 0", "zero"},
             {"dimension: 2\nsizes: 65536 1048577", "more than"},  // past 2^36
             {"dimension: 2\nsizes: 65536 65537", "truncated"},    // within it
             {"dimension: 2\nsizes: 6 3", "truncated"}}) {
        const auto path = write("bad.nrrd", header({"type: uchar", sizes, "encoding: raw"}) + data);
        const std::string msg = errorMessage([&] { readNrrdArray(path); });
        EXPECT_TRUE(contains(msg, path)) << sizes;
        EXPECT_TRUE(contains(msg, why)) << sizes << ": " << msg;
    }
}

TEST_F(TestNrrd, TablesRoundTripExactly) {
    const std::vector<double> table = {1.0 / 3.0, -0.0, 1e308, 5e-324, 42.0, 7.0};
    std::ostringstream out;
    writeNrrdTable(out, 3, 2, table.data(), "a,b,c");
    const std::string path = write("t.nrrd", out.str());
    EXPECT_TRUE(contains(out.str(), "sizes: 3 2\n"));
    EXPECT_TRUE(contains(out.str(), "columns:=a,b,c\n"));
    const NrrdArray a = readNrrdArray(path);
    EXPECT_EQ(a.sizes, (std::vector<std::size_t>{3, 2}));
    EXPECT_EQ(std::memcmp(a.values.data(), table.data(), sizeof(double) * 6), 0);

    // NRRD has no empty axes: an empty table is refused, and nothing is written.
    std::ostringstream none;
    errorMessage([&] { writeNrrdTable(none, 3, 0, nullptr, "a,b,c"); }, ErrorKind::Usage);
    EXPECT_TRUE(none.str().empty());
}

}  // namespace
}  // namespace vdbhatch
