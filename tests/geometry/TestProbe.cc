// Probe I/O: the point text parsed in parallel chunks as in one pass, point files by name
// (text, NRRD 3 x N, .npy N x 3), and the three output tables holding the same values.
#include <gtest/gtest.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/geometry/Probe.h>
#include <vdbhatch/io/Npy.h>
#include <vdbhatch/io/Nrrd.h>

#include <charconv>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "TestUtil.h"

namespace vdbhatch {
namespace {

using test::contains;
using test::encode;
using test::errorMessage;

/// @a n random points as text, one per line, every number written in full precision.
std::string pointText(std::size_t n, std::vector<openvdb::Vec3d>& points) {
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-1e3, 1e3);
    std::string text;
    char buf[32];
    for (std::size_t i = 0; i < n; ++i) {
        openvdb::Vec3d p(u(rng), u(rng), u(rng));
        points.push_back(p);
        for (int a = 0; a < 3; ++a) {
            text.append(buf, std::to_chars(buf, buf + sizeof buf, p[a]).ptr);
            text += a == 2 ? (i % 7 == 0 ? "  # comment\n" : "\n") : (i % 3 ? "\t" : " ");
        }
        if (i % 11 == 0) text += "\n";  // blank lines between
    }
    return text;
}

TEST(TestProbe, TextOfManyChunksParsesAsOnePass) {
    std::vector<openvdb::Vec3d> points;
    const std::string text = pointText(150000, points);  // ~9 MB: several 1 MiB chunks
    ASSERT_GT(text.size(), std::size_t(4) << 20);
    EXPECT_EQ(parsePoints(text, "t"), points);  // exact doubles, in order
    // No newline at the end, and CRLF line ends.
    EXPECT_EQ(parsePoints("1 2 3\r\n4 5 6", "t"),
              (std::vector<openvdb::Vec3d>{{1, 2, 3}, {4, 5, 6}}));
    EXPECT_TRUE(parsePoints("", "t").empty());
    EXPECT_TRUE(parsePoints("# nothing\n\n", "t").empty());
}

TEST(TestProbe, FirstErrorIsReportedWithItsLineWhateverChunkItIsIn) {
    std::vector<openvdb::Vec3d> points;
    std::string text = pointText(150000, points);
    // Two bad lines, both far past the first chunk: the earlier one is reported.
    std::size_t line = 1, at = 0;
    for (; line < 90000; ++line) at = text.find('\n', at) + 1;
    const std::size_t second = text.find('\n', text.find('\n', at + 100000) + 1) + 1;
    text.insert(second, "1 2\n");
    text.insert(at, "1 two 3\n");
    const std::string msg = errorMessage([&] { parsePoints(text, "pts.txt"); });
    EXPECT_TRUE(contains(msg, "pts.txt:" + std::to_string(line) + ": 'two'")) << msg;
}

class TestProbeFiles : public ::testing::Test {
protected:
    std::string write(const std::string& name, const std::string& bytes) {
        const std::string path = mDir.file(name);
        test::writeFile(path, bytes);
        return path;
    }
    test::TempDir mDir;
};

TEST_F(TestProbeFiles, PointFilesAreReadByTheirNames) {
    const std::vector<double> xyz = {1.5, -2, 3, 4, 5, 6.25};
    const std::vector<openvdb::Vec3d> expected = {{1.5, -2, 3}, {4, 5, 6.25}};
    const std::string nrrd = write("p.nrrd",
                                   "NRRD0004\ntype: double\ndimension: 2\nsizes: 3 2\n"
                                   "endian: little\nencoding: raw\n\n" +
                                       encode(xyz, Endian::Little));
    EXPECT_EQ(readPointFile(nrrd), expected);
    std::ostringstream npy;
    writeNpyTable(npy, 3, 2, xyz.data());
    EXPECT_EQ(readPointFile(write("p.npy", npy.str())), expected);
    EXPECT_EQ(readPointFile(write("p.txt", "1.5 -2 3\n4 5 6.25\n")), expected);
    // A name without a known extension is text, whatever its bytes.
    const std::string msg = errorMessage([&] { readPointFile(write("p.dat", npy.str())); });
    EXPECT_TRUE(contains(msg, "p.dat:1:")) << msg;
}

TEST_F(TestProbeFiles, BinaryPointsOfTheWrongShapeOrNotFiniteAreRefused) {
    auto nrrd = [&](const std::string& sizes, const std::vector<double>& v) {
        return write("p.nrrd", "NRRD0004\ntype: double\ndimension: 2\nsizes: " + sizes +
                                   "\nendian: little\nencoding: raw\n\n" +
                                   encode(v, Endian::Little));
    };
    std::string path = nrrd("2 3", std::vector<double>(6, 0.0));
    EXPECT_TRUE(contains(errorMessage([&] { readPointFile(path); }), "3 x N"));
    path = nrrd("3 2", {0, 0, 0, 1, std::numeric_limits<double>::quiet_NaN(), 0});
    EXPECT_TRUE(contains(errorMessage([&] { readPointFile(path); }), "point 1"));
    std::ostringstream npy;
    const std::vector<double> zeros(6, 0.0);
    writeNpyTable(npy, 2, 3, zeros.data());
    path = write("p.npy", npy.str());
    const std::string msg = errorMessage([&] { readPointFile(path); });
    EXPECT_TRUE(contains(msg, "(N, 3)")) << msg;
    EXPECT_TRUE(contains(msg, "3 x 2")) << msg;
}

TEST(TestProbe, TablesHoldTheCsvValues) {
    std::vector<ProbeResult> results(5000);
    std::mt19937_64 rng(3);
    std::normal_distribution<double> n;
    for (ProbeResult& r : results) {
        r.position = openvdb::Vec3d(n(rng), n(rng), n(rng));
        r.value = n(rng);
        r.gradient = openvdb::Vec3d(n(rng), 0.0, -n(rng));
        r.curvature.k1 = n(rng) * 1e-7;
        r.curvature.k2 = n(rng) * 1e7;
        r.curvature.e1 = openvdb::Vec3d(n(rng), n(rng), n(rng));
        r.curvature.e2 = openvdb::Vec3d(n(rng), n(rng), n(rng));
        r.curvature.flags = static_cast<std::uint32_t>(rng() % 16);
    }
    results[7].value = std::numeric_limits<double>::quiet_NaN();  // written as 0, never NaN
    const ProbeTable probed = probeTable(results);
    std::ostringstream csv;
    writeProbeCsv(csv, probed);
    ASSERT_EQ(probed.rows, results.size());
    const std::vector<double> table(probed.row(0), probed.row(probed.rows));
    EXPECT_EQ(table[7 * kProbeColumns + 3], 0.0);

    std::istringstream in(csv.str());
    std::string row;
    std::getline(in, row);
    EXPECT_EQ(row, kProbeCsvHeader);
    std::size_t i = 0, rows = 0;
    while (std::getline(in, row)) {
        std::istringstream fields(row);
        std::string field;
        while (std::getline(fields, field, ',')) {
            double v = 0.0;
            std::from_chars(field.data(), field.data() + field.size(), v);
            ASSERT_LT(i, table.size());
            ASSERT_EQ(v, table[i]) << "row " << rows << ": " << row;  // shortest, and exact
            ++i;
        }
        ++rows;
    }
    EXPECT_EQ(rows, results.size());
    EXPECT_EQ(i, table.size());
}

}  // namespace
}  // namespace vdbhatch
