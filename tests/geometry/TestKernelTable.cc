// The kernel table (geometry/Kernel.h: kernelTable, kernelInfo, kernelChoices,
// benchmarkedKernels): every row parses back from its name, has even taps and a reach inside
// them, is listed by the help's choices, and the benchmarks compare every kernel without a
// parameter once and each one with a parameter at its benchmarked values.
#include <gtest/gtest.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/geometry/Kernel.h>

#include <set>
#include <string>
#include <vector>

#include "TestUtil.h"

namespace vdbhatch {
namespace {

using test::contains;
using test::errorMessage;

/// The spellings of a row: its name, or NAME:VALUE at each benchmarked value and the ends
/// of the accepted range.
std::vector<std::string> spellings(const KernelInfo& k) {
    if (!k.parameter) return {k.name};
    std::vector<std::string> out;
    for (double v : k.benchmarked) {
        out.push_back(KernelSpec{k.type, v}.name());
    }
    out.push_back(std::string(k.name) + ":0.5");
    out.push_back(std::string(k.name) + ":4");
    return out;
}

std::vector<std::string> split(const std::string& s, char separator) {
    std::vector<std::string> out(1);
    for (char c : s) {
        if (c == separator)
            out.emplace_back();
        else
            out.back() += c;
    }
    return out;
}

TEST(TestKernelTable, EveryRowParsesBackFromItsName) {
    std::set<std::string> names;
    std::set<int> types;
    for (const KernelInfo& k : kernelTable()) {
        ASSERT_NE(k.name, nullptr);
        EXPECT_TRUE(names.insert(k.name).second) << "duplicate name " << k.name;
        EXPECT_TRUE(types.insert(static_cast<int>(k.type)).second) << k.name;
        EXPECT_EQ(&kernelInfo(k.type), &k) << k.name;
        ASSERT_NE(k.summary, nullptr);
        EXPECT_FALSE(std::string(k.summary).empty()) << k.name;
        EXPECT_NE(k.taps, nullptr);
        EXPECT_NE(k.voxelRadius, nullptr);
        EXPECT_NE(k.weights, nullptr);
        for (const std::string& name : spellings(k)) {
            const KernelSpec spec = KernelSpec::parse(name);
            EXPECT_EQ(spec.type, k.type) << name;
            EXPECT_EQ(spec.name(), name);
            EXPECT_EQ(KernelSpec::parse(spec.name()), spec) << name;
        }
        // A kernel with a parameter needs it; one without takes none.
        const std::string bare = k.name;
        if (k.parameter) {
            errorMessage([&] { KernelSpec::parse(bare); }, ErrorKind::Usage);
        } else {
            errorMessage([&] { KernelSpec::parse(bare + ":1"); }, ErrorKind::Usage);
        }
    }
    EXPECT_EQ(types.size(), kernelTable().size());
}

TEST(TestKernelTable, TapsAreEvenAndHoldTheVoxelReach) {
    for (const KernelInfo& k : kernelTable()) {
        std::vector<double> sigmas = {1.0};
        if (k.parameter) sigmas = {0.5, 0.7, 1.0, 1.3, 1.5, 2.0, 2.6, 3.3, 4.0};
        for (double sigma : sigmas) {
            const KernelSpec spec{k.type, sigma};
            const int taps = k.taps(sigma);
            EXPECT_EQ(spec.taps(), taps);
            EXPECT_EQ(spec.voxelRadius(), k.voxelRadius(sigma));
            EXPECT_GE(taps, 2) << spec.name();
            EXPECT_EQ(taps % 2, 0) << spec.name();
            // Samples at voxels read no further than samples between them.
            EXPECT_GE(spec.voxelRadius(), 1) << spec.name();
            EXPECT_LE(spec.voxelRadius(), taps / 2) << spec.name();
        }
    }
}

TEST(TestKernelTable, KernelChoicesListsEveryRowInOrder) {
    const std::vector<KernelInfo>& table = kernelTable();
    const std::vector<std::string> choices = split(kernelChoices("|"), '|');
    ASSERT_EQ(choices.size(), table.size());
    for (std::size_t i = 0; i < table.size(); ++i) {
        const std::string expected = table[i].parameter
                                         ? std::string(table[i].name) + ":" + table[i].parameter
                                         : std::string(table[i].name);
        EXPECT_EQ(choices[i], expected);
    }
    EXPECT_EQ(kernelChoices("|"), "central|bspline|bspline-qi|catmull-rom|gauss:SIGMA");
    EXPECT_EQ(kernelChoices(", "), "central, bspline, bspline-qi, catmull-rom, gauss:SIGMA");
    // The parser's error for an unknown name lists them.
    EXPECT_TRUE(contains(errorMessage([] { KernelSpec::parse("lanczos"); }, ErrorKind::Usage),
                         kernelChoices(", ")));
}

TEST(TestKernelTable, BenchmarkedKernelsHoldEveryKernelWithoutAParameterOnce) {
    const std::vector<KernelSpec> bench = benchmarkedKernels();
    std::size_t expected = 0;
    for (const KernelInfo& k : kernelTable()) {
        std::size_t count = 0;
        std::vector<double> sigmas;
        for (const KernelSpec& s : bench) {
            if (s.type != k.type) continue;
            ++count;
            sigmas.push_back(s.sigma);
        }
        if (k.parameter) {
            EXPECT_FALSE(k.benchmarked.empty()) << k.name;
            EXPECT_EQ(sigmas, k.benchmarked) << k.name;
            for (double v : k.benchmarked) {
                // Every benchmarked value is one the parser accepts.
                EXPECT_NO_THROW(KernelSpec::parse(KernelSpec{k.type, v}.name())) << v;
            }
        } else {
            EXPECT_TRUE(k.benchmarked.empty()) << k.name;
            EXPECT_EQ(count, 1u) << k.name;
        }
        expected += k.parameter ? k.benchmarked.size() : 1;
    }
    EXPECT_EQ(bench.size(), expected);
    // In table order, and no kernel twice.
    const auto row = [](const KernelSpec& s) { return &kernelInfo(s.type) - kernelTable().data(); };
    for (std::size_t i = 0; i < bench.size(); ++i) {
        for (std::size_t j = i + 1; j < bench.size(); ++j) {
            EXPECT_FALSE(bench[i] == bench[j]) << bench[i].name();
            EXPECT_LE(row(bench[i]), row(bench[j])) << bench[i].name() << " " << bench[j].name();
        }
    }
    EXPECT_EQ(bench.front().name(), "central");
    EXPECT_EQ(bench.back().name(), "gauss:2");
}

}  // namespace
}  // namespace vdbhatch
