// readRest: the rest of a stream read whole, from where it stands, whether the stream can
// seek (a file: one read of its size) or not (a pipe: through a string).
#include <gtest/gtest.h>
#include <vdbhatch/util/ReadRest.h>

#include <istream>
#include <sstream>
#include <streambuf>
#include <string>

namespace vdbhatch {
namespace {

/// A stream buffer that can only be read forward, as a pipe.
class ForwardOnly : public std::streambuf {
public:
    explicit ForwardOnly(std::string text) : mText(std::move(text)) {
        setg(mText.data(), mText.data(), mText.data() + mText.size());
    }

private:
    std::string mText;
};

TEST(TestReadRest, SeekableStreamsAreReadFromWhereTheyStand) {
    std::istringstream in("header\npayload bytes");
    std::string line;
    std::getline(in, line);
    const ByteArray rest = readRest(in);
    EXPECT_EQ(rest.text(), "payload bytes");
    std::istringstream empty("");
    EXPECT_EQ(readRest(empty).size, 0u);
}

TEST(TestReadRest, StreamsThatCannotSeekAreReadToTheirEnd) {
    ForwardOnly buffer("a\nb c\n");
    std::istream in(&buffer);
    in.get();
    EXPECT_EQ(readRest(in).text(), "\nb c\n");
    ForwardOnly none("");
    std::istream empty(&none);
    EXPECT_EQ(readRest(empty).size, 0u);
}

}  // namespace
}  // namespace vdbhatch
