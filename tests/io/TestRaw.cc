// Headerless raw volumes: every sample type the user may name, both byte orders, and files
// whose size does not match what the user said they hold.
#include <gtest/gtest.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/io/Raw.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "TestUtil.h"

namespace vdbhatch {
namespace {

using test::encode;

RawSpec spec(std::array<std::size_t, 3> dims, SampleType type, Endian endian = Endian::Little) {
    RawSpec s;
    s.dims = dims;
    s.type = type;
    s.endian = endian;
    return s;
}

class TestRaw : public ::testing::Test {
protected:
    std::string write(const std::string& name, const std::string& bytes) {
        const std::string path = mDir.file(name);
        test::writeFile(path, bytes);
        return path;
    }

    /// Reads @a values written as @a type in @a endian and expects them back as floats.
    template <typename T>
    void expectReadsBack(const std::vector<T>& values, SampleType type, Endian endian) {
        ASSERT_EQ(values.size(), 12u);
        const auto path = write("v.raw", encode(values, endian));
        RawSpec s = spec({2, 3, 2}, type, endian);
        s.spacing = {0.5, 1.0, 4.0};
        const DenseVolume vol = readRaw(path, s);
        EXPECT_EQ(vol.dims, (std::array<std::size_t, 3>{2, 3, 2}));
        EXPECT_EQ(vol.spacing, (std::array<double, 3>{0.5, 1.0, 4.0}));
        EXPECT_EQ(vol.origin, (std::array<double, 3>{0.0, 0.0, 0.0}));
        ASSERT_EQ(vol.values.size(), values.size());
        for (std::size_t k = 0; k < 2; ++k)
            for (std::size_t j = 0; j < 3; ++j)
                for (std::size_t i = 0; i < 2; ++i) {
                    EXPECT_EQ(vol.at(i, j, k), static_cast<float>(values[(k * 3 + j) * 2 + i]))
                        << sampleTypeName(type) << " " << i << j << k;
                }
    }

    test::TempDir mDir;
};

TEST_F(TestRaw, ReadsUInt8) {
    expectReadsBack<std::uint8_t>({0, 1, 2, 127, 128, 200, 255, 3, 4, 5, 6, 7}, SampleType::UInt8,
                                  Endian::Little);
}

TEST_F(TestRaw, ReadsUInt16InBothByteOrders) {
    const std::vector<std::uint16_t> v = {0, 1, 255, 256, 4095, 32768, 40000, 65535, 2, 3, 4, 513};
    expectReadsBack(v, SampleType::UInt16, Endian::Little);
    expectReadsBack(v, SampleType::UInt16, Endian::Big);
}

TEST_F(TestRaw, ReadsInt16InBothByteOrders) {
    const std::vector<std::int16_t> v = {-32768, -1024, -1, 0, 1, 1024, 32767, -2, 2, -3, 3, 300};
    expectReadsBack(v, SampleType::Int16, Endian::Little);
    expectReadsBack(v, SampleType::Int16, Endian::Big);
}

TEST_F(TestRaw, ReadsFloat32InBothByteOrders) {
    const std::vector<float> v = {-1.5f, 0.0f, 1e-20f, 3.5e20f, 0.1f, -7.25f,
                                  1.0f,  2.0f, 3.0f,   4.0f,    5.0f, 6.0f};
    expectReadsBack(v, SampleType::Float32, Endian::Little);
    expectReadsBack(v, SampleType::Float32, Endian::Big);
}

TEST_F(TestRaw, ReadsOtherTypes) {
    expectReadsBack<std::int8_t>({-128, -1, 0, 1, 127, 5, 6, 7, 8, 9, 10, 11}, SampleType::Int8,
                                 Endian::Little);
    expectReadsBack<std::int32_t>({-100000, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 100000},
                                  SampleType::Int32, Endian::Big);
    expectReadsBack<std::uint32_t>({0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 4000000}, SampleType::UInt32,
                                   Endian::Little);
    expectReadsBack<double>({-0.5, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 1e100}, SampleType::Float64,
                            Endian::Big);
}

TEST_F(TestRaw, SizeMismatchEitherWayIsAnInputError) {
    const RawSpec s = spec({2, 2, 2}, SampleType::UInt16);
    for (std::size_t bytes : {15u, 17u, 0u, 8u}) {
        const auto path = write("m" + std::to_string(bytes) + ".raw", std::string(bytes, '\1'));
        try {
            readRaw(path, s);
            ADD_FAILURE() << bytes << " bytes accepted";
        } catch (const Error& e) {
            const std::string msg = e.what();
            EXPECT_EQ(e.kind(), ErrorKind::Input) << msg;
            EXPECT_NE(msg.find(path), std::string::npos) << msg;
            EXPECT_NE(msg.find("holds " + std::to_string(bytes) + " bytes"), std::string::npos)
                << msg;
            EXPECT_NE(msg.find("needs 16"), std::string::npos) << msg;
        }
    }
}

TEST_F(TestRaw, MissingFileAndBadSpecs) {
    const std::string missing = mDir.file("absent.raw");
    try {
        readRaw(missing, spec({1, 1, 1}, SampleType::UInt8));
        ADD_FAILURE() << "missing file accepted";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Input);
        EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
    }

    const auto path = write("one.raw", std::string(1, '\0'));
    try {
        readRaw(path, spec({1, 0, 1}, SampleType::UInt8));
        ADD_FAILURE() << "zero size accepted";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Input) << e.what();
    }
    RawSpec negative = spec({1, 1, 1}, SampleType::UInt8);
    negative.spacing = {1.0, -1.0, 1.0};
    EXPECT_THROW(readRaw(path, negative), Error);
}

TEST_F(TestRaw, ParseSampleTypeKnowsEveryName) {
    for (SampleType t :
         {SampleType::UInt8, SampleType::Int8, SampleType::UInt16, SampleType::Int16,
          SampleType::UInt32, SampleType::Int32, SampleType::Float32, SampleType::Float64}) {
        EXPECT_EQ(parseSampleType(sampleTypeName(t)), t) << sampleTypeName(t);
    }
}

TEST_F(TestRaw, ParseSampleTypeRefusesUnknownNamesAsUsage) {
    for (const std::string name : {"uint64", "float", "UINT8", "", "short"}) {
        try {
            parseSampleType(name);
            ADD_FAILURE() << "'" << name << "' accepted";
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), ErrorKind::Usage) << e.what();
            EXPECT_NE(std::string(e.what()).find("'" + name + "'"), std::string::npos) << e.what();
        }
    }
}

}  // namespace
}  // namespace vdbhatch
