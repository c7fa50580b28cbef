// Names from files made safe to show (util/Text.h): valid UTF-8 passes unchanged, anything
// else becomes U+FFFD, one per offending byte.
#include <gtest/gtest.h>
#include <vdbhatch/util/Text.h>

namespace vdbhatch {
namespace {

const std::string kR = "\xEF\xBF\xBD";  // U+FFFD

TEST(TestText, ValidUtf8PassesUnchanged) {
    for (const std::string& s :
         {std::string(""), std::string("density"), std::string("Dichte \xC3\xA4"),
          std::string("\xE6\xB8\xA9\xE5\xBA\xA6"),  // CJK
          std::string("\xF0\x9F\x94\xA5"),          // U+1F525
          kR})
        EXPECT_EQ(printable(s), s);
}

TEST(TestText, BadBytesAndControlsBecomeReplacementCharacters) {
    EXPECT_EQ(printable("a\xFF"
                        "b"),
              "a" + kR + "b");
    EXPECT_EQ(printable("\x1B[31mred"), kR + "[31mred");  // a terminal escape, defused
    EXPECT_EQ(printable(std::string("nul\0x", 5)), "nul" + kR + "x");
    EXPECT_EQ(printable("tab\tdel\x7F"), "tab" + kR + "del" + kR);
    EXPECT_EQ(printable("\xC0\xAF"), kR + kR);                    // overlong '/'
    EXPECT_EQ(printable("\xED\xA0\x80"), kR + kR + kR);           // a surrogate
    EXPECT_EQ(printable("\xF4\x90\x80\x80"), kR + kR + kR + kR);  // beyond U+10FFFF
    EXPECT_EQ(printable("\xE6\xB8"), kR + kR);                    // cut short
    EXPECT_EQ(printable("\x80"
                        "ok"),
              kR + "ok");  // a lone continuation byte
}

}  // namespace
}  // namespace vdbhatch
