// File-name extensions (util/Path.h): a suffix match that ignores ASCII case.
#include <gtest/gtest.h>
#include <vdbhatch/util/Path.h>

namespace vdbhatch {
namespace {

TEST(TestPath, HasExtensionMatchesTheEndOfTheName) {
    EXPECT_TRUE(hasExtension("drawing.svg", ".svg"));
    EXPECT_TRUE(hasExtension("/some/dir/drawing.svg", ".svg"));
    EXPECT_TRUE(hasExtension(".svg", ".svg"));
    EXPECT_TRUE(hasExtension("volume.nhdr", ".nhdr"));
    EXPECT_FALSE(hasExtension("drawing.svgz", ".svg"));
    EXPECT_FALSE(hasExtension("drawing.pdf", ".svg"));
    EXPECT_FALSE(hasExtension("drawing_svg", ".svg"));
    EXPECT_FALSE(hasExtension("dir.svg/drawing", ".svg"));
    EXPECT_FALSE(hasExtension("drawing.svg ", ".svg"));
    // A name shorter than the extension.
    EXPECT_FALSE(hasExtension("svg", ".svg"));
    EXPECT_FALSE(hasExtension("", ".svg"));
}

TEST(TestPath, HasExtensionIgnoresAsciiCase) {
    EXPECT_TRUE(hasExtension("DRAWING.SVG", ".svg"));
    EXPECT_TRUE(hasExtension("drawing.Svg", ".svg"));
    EXPECT_TRUE(hasExtension("drawing.svg", ".SVG"));
    EXPECT_TRUE(hasExtension("Volume.NRRD", ".nrrd"));
    EXPECT_FALSE(hasExtension("DRAWING.SVGZ", ".svg"));
    // Bytes outside ASCII compare as they are (UTF-8 names, no locale).
    EXPECT_TRUE(hasExtension("\xC3\xA9t\xC3\xA9.PNG", ".png"));
    EXPECT_TRUE(hasExtension("x.\xC3\xA9", ".\xC3\xA9"));
    EXPECT_FALSE(hasExtension("x.\xC3\x89", ".\xC3\xA9"));
}

}  // namespace
}  // namespace vdbhatch
