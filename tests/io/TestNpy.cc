// NumPy .npy arrays: hand-built files of each format version, value type, byte order and
// memory order, round trips through writeNpyTable, and malformed files refused by name.
// tests/python/test_probe_io.py checks the same files against NumPy itself.
#include <gtest/gtest.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/io/Npy.h>

#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

#include "TestUtil.h"

namespace vdbhatch {
namespace {

using test::contains;
using test::encode;
using test::errorMessage;

/// An .npy file of format @a major with the header dict @a dict (padded as NumPy pads it).
std::string npy(int major, std::string dict, const std::string& data) {
    const std::size_t prefix = 8 + (major == 1 ? 2 : 4);
    dict.append(63 - (prefix + dict.size()) % 64, ' ');
    dict += '\n';
    std::string out = "\x93NUMPY";
    out += char(major);
    out += '\0';
    const std::size_t n = dict.size();
    out += char(n & 0xff);
    out += char(n >> 8);
    if (major != 1) out += std::string(2, '\0');
    return out + dict + data;
}

std::string dict(const std::string& descr, const std::string& order, const std::string& shape) {
    return "{'descr': '" + descr + "', 'fortran_order': " + order + ", 'shape': " + shape + ", }";
}

class TestNpy : public ::testing::Test {
protected:
    std::string write(const std::string& bytes) {
        const std::string path = mDir.file("a.npy");
        test::writeFile(path, bytes);
        return path;
    }
    void expectRefused(const std::string& bytes, const std::string& why) {
        const std::string path = write(bytes);
        const std::string msg = errorMessage([&] { readNpy(path); });
        EXPECT_TRUE(contains(msg, path));
        EXPECT_TRUE(contains(msg, why));
    }
    test::TempDir mDir;
};

TEST_F(TestNpy, ReadsEveryVersionTypeAndByteOrder) {
    const std::vector<double> d = {0.1, -2.0, 3.5, 1e-300, 5.0, 6.0};
    const NpyArray a =
        readNpy(write(npy(1, dict("<f8", "False", "(2, 3)"), encode(d, Endian::Little))));
    EXPECT_EQ(a.shape, (std::vector<std::size_t>{2, 3}));
    EXPECT_EQ(a.values, d);
    EXPECT_EQ(readNpy(write(npy(2, dict(">f8", "False", "(6,)"), encode(d, Endian::Big)))).values,
              d);
    const std::vector<float> f = {0.5f, -1.25f, 3.0f};
    EXPECT_EQ(
        readNpy(write(npy(3, dict("<f4", "False", "(1, 3)"), encode(f, Endian::Little)))).values,
        (std::vector<double>{0.5, -1.25, 3.0}));
    const std::vector<std::int16_t> i = {-7, 300, 2};
    EXPECT_EQ(readNpy(write(npy(1, dict(">i2", "False", "(3,)"), encode(i, Endian::Big)))).values,
              (std::vector<double>{-7, 300, 2}));
    const std::vector<std::uint8_t> u = {1, 2, 255};
    EXPECT_EQ(
        readNpy(write(npy(1, dict("|u1", "False", "(3,)"), encode(u, Endian::Little)))).values,
        (std::vector<double>{1, 2, 255}));
}

TEST_F(TestNpy, FortranOrderIsReorderedToC) {
    // The 2 x 3 array [[1, 2, 3], [4, 5, 6]] stored column by column.
    const std::vector<double> columns = {1, 4, 2, 5, 3, 6};
    const NpyArray a =
        readNpy(write(npy(1, dict("<f8", "True", "(2, 3)"), encode(columns, Endian::Little))));
    EXPECT_EQ(a.values, (std::vector<double>{1, 2, 3, 4, 5, 6}));
    // Three axes: element (i, j, k) of shape (2, 2, 2) at i + 2j + 4k in the file.
    std::vector<double> f(8);
    for (int v = 0; v < 8; ++v) f[static_cast<std::size_t>(v)] = v;
    const NpyArray b =
        readNpy(write(npy(1, dict("<f8", "True", "(2, 2, 2)"), encode(f, Endian::Little))));
    EXPECT_EQ(b.values, (std::vector<double>{0, 4, 2, 6, 1, 5, 3, 7}));
}

TEST_F(TestNpy, TablesRoundTripWithAlignedData) {
    const std::vector<double> table = {1.0 / 3.0, -0.0, 1e308, 5e-324, 42.0, 7.0, 8.0, 9.0};
    std::ostringstream out;
    writeNpyTable(out, 4, 2, table.data());
    const std::string bytes = out.str();
    EXPECT_EQ((bytes.size() - table.size() * sizeof(double)) % 64, 0u);  // NumPy's alignment
    EXPECT_TRUE(contains(bytes, "'shape': (2, 4)"));
    const NpyArray a = readNpy(write(bytes));
    EXPECT_EQ(a.shape, (std::vector<std::size_t>{2, 4}));
    EXPECT_EQ(encode(a.values, Endian::Little), encode(table, Endian::Little));  // -0.0 too

    std::ostringstream empty;
    writeNpyTable(empty, 16, 0, nullptr);
    EXPECT_EQ(readNpy(write(empty.str())).shape, (std::vector<std::size_t>{0, 16}));
}

TEST_F(TestNpy, MalformedFilesAreRefused) {
    const std::string six = encode(std::vector<double>(6, 1.0), Endian::Little);
    expectRefused("", "magic");
    expectRefused("\x93NUMPZ\x01\x00", "magic");
    expectRefused(npy(4, dict("<f8", "False", "(6,)"), six), "version 4");
    expectRefused(npy(1, dict("<f8", "False", "(6,)"), six).substr(0, 20), "truncated");
    expectRefused(npy(1, dict("<f8", "False", "(7,)"), six), "shape needs 56");
    expectRefused(npy(1, dict("<f8", "False", "(5,)"), six), "shape needs 40");
    expectRefused(npy(1, dict("<c16", "False", "(3,)"), six), "'c16'");
    expectRefused(npy(1, dict("<i8", "False", "(6,)"), six), "'i8'");
    expectRefused(npy(1, "{'descr': [('x', '<f8')], 'fortran_order': False, 'shape': (6,), }", six),
                  "structured");
    expectRefused(npy(1, dict("<f8", "Maybe", "(6,)"), six), "fortran_order");
    expectRefused(npy(1, dict("<f8", "False", "6"), six), "not a tuple");
    expectRefused(npy(1, dict("<f8", "False", "(a, 6)"), six), "bad .npy 'shape'");
    expectRefused(npy(1, dict("<f8", "False", "(99999999999999, 6)"), six), "too large");
    expectRefused(npy(1, dict("<f8", "False", "(65536, 65536, 32)"), six), "2^36");
    // Past 2^32 (2048^3 is 2^33) but within the limit: refused for the payload it lacks.
    expectRefused(npy(1, dict("<u1", "False", "(2048, 2048, 2048)"), six), "shape needs");
    expectRefused(npy(1, "{'descr': '<f8', 'shape': (6,), }", six), "'fortran_order'");
}

}  // namespace
}  // namespace vdbhatch
