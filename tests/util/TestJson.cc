// JSON numbers (util/Json.h): 9 significant digits as "%.9g" writes them, so float options
// read back exactly; integral values print as integers; non-finite values become null.
#include <gtest/gtest.h>
#include <vdbhatch/util/Json.h>

#include <cmath>
#include <limits>
#include <string>

namespace vdbhatch {
namespace {

std::string dump(double v) { return jsonNumber(v).dump(); }

TEST(TestJson, IntegralValuesPrintAsIntegers) {
    EXPECT_EQ(dump(2.0), "2");
    EXPECT_EQ(dump(0.0), "0");
    EXPECT_EQ(dump(-0.0), "0");
    EXPECT_EQ(dump(-3.0), "-3");
    EXPECT_EQ(dump(65535.0), "65535");
    EXPECT_TRUE(jsonNumber(2.0).is_number_integer());
    EXPECT_FALSE(jsonNumber(2.5).is_number_integer());
    // Rounded to 9 digits first: 123456789012 is 1.23456789e+11, an integer.
    EXPECT_EQ(dump(123456789012.0), "123456789000");
    // And 1.9999999999 rounds to 2.
    EXPECT_EQ(dump(1.9999999999), "2");
    // Integers beyond 2^53 stay floating point.
    EXPECT_TRUE(jsonNumber(1e20).is_number_float());
    EXPECT_DOUBLE_EQ(jsonNumber(1e20).get<double>(), 1e20);
}

TEST(TestJson, NumbersKeepNineSignificantDigits) {
    EXPECT_EQ(dump(0.1f), "0.100000001");
    EXPECT_EQ(dump(0.1), "0.1");
    EXPECT_EQ(dump(0.5), "0.5");
    EXPECT_EQ(dump(-2.25), "-2.25");
    EXPECT_EQ(dump(1.0 / 3.0), "0.333333333");
    EXPECT_EQ(dump(M_PI), "3.14159265");
    EXPECT_DOUBLE_EQ(jsonNumber(1e-7).get<double>(), 1e-7);
    EXPECT_DOUBLE_EQ(jsonNumber(12345.678901234).get<double>(), 12345.6789);
}

TEST(TestJson, EveryFloatReadsBackExactly) {
    for (float f : {0.1f, 0.2f, 1.2f, 0.3f, 1e-6f, 3.4e38f, -7.77f, 1.0f / 3.0f, 0.02f, 2.5e-3f}) {
        const Json j = Json::parse(jsonNumber(f).dump());
        EXPECT_EQ(static_cast<float>(j.get<double>()), f) << jsonNumber(f).dump();
    }
}

TEST(TestJson, NonFiniteValuesBecomeNull) {
    EXPECT_TRUE(jsonNumber(std::numeric_limits<double>::quiet_NaN()).is_null());
    EXPECT_TRUE(jsonNumber(std::numeric_limits<double>::infinity()).is_null());
    EXPECT_TRUE(jsonNumber(-std::numeric_limits<double>::infinity()).is_null());
    EXPECT_EQ(dump(std::numeric_limits<double>::quiet_NaN()), "null");
    // The largest finite double is a number (too large to be an integer).
    EXPECT_TRUE(jsonNumber(std::numeric_limits<double>::max()).is_number_float());
}

}  // namespace
}  // namespace vdbhatch
