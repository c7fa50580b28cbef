// vdb_hatch_view headless: small analytic scenes rendered through EGL (Mesa's llvmpipe here)
// and judged by measured properties, not golden images: toon has two tones, silhouettes ring
// a sphere and widen with their threshold, strokes alone show front and back colours, white
// hides back strokes, the camera changes the picture, the same input gives the same bytes.
#include <gtest/gtest.h>

#define STB_IMAGE_IMPLEMENTATION
#include <openvdb/tools/Composite.h>
#include <openvdb/tools/LevelSetSphere.h>
#include <stb/stb_image.h>
#include <vdbhatch/io/VolumeFile.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <numeric>
#include <set>

#include "TestUtil.h"

namespace vdbhatch {
namespace {

using test::contains;
using test::readBytes;

struct Image {
    int w = 0, h = 0;
    std::vector<unsigned char> rgb;
    const unsigned char* at(int x, int y) const { return &rgb[(std::size_t(y) * w + x) * 3]; }
};

Image readPng(const std::string& path) {
    Image img;
    int n = 0;
    unsigned char* data = stbi_load(path.c_str(), &img.w, &img.h, &n, 3);
    if (!data) return img;
    img.rgb.assign(data, data + std::size_t(img.w) * img.h * 3);
    stbi_image_free(data);
    return img;
}

test::CommandResult runView(const std::string& args) {
    return test::runCommand(std::string(VDBHATCH_VIEW) + " " + args);
}

class Viewer : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        dir = new test::TempDir();
        sphere = dir->file("sphere.vdb");
        ASSERT_EQ(test::runCli("make sphere --half-width 4 -o " + sphere).exitCode, 0);
        torus = test::torusScene().volume;
        strokes = test::torusScene().strokes;
    }
    static void TearDownTestSuite() { delete dir; }

    /// Renders @a volume with @a args at 160x160 and reads the PNG back.
    Image render(const std::string& volume, const std::string& args) {
        const std::string out = mDir.file("r" + std::to_string(mCount++) + ".png");
        const auto r = runView(volume + " --size 160x160 --quiet --render " + out + " " + args);
        EXPECT_EQ(r.exitCode, 0) << r.output;
        return readPng(out);
    }

    static test::TempDir* dir;
    static std::string sphere, torus, strokes;
    test::TempDir mDir;
    int mCount = 0;
};
test::TempDir* Viewer::dir = nullptr;
std::string Viewer::sphere, Viewer::torus, Viewer::strokes;

bool isWhite(const unsigned char* p) { return p[0] == 255 && p[1] == 255 && p[2] == 255; }
bool isBlack(const unsigned char* p) { return p[0] < 10 && p[1] < 10 && p[2] < 10; }

TEST_F(Viewer, ToonHasExactlyTwoTonesOnTheObject) {
    const Image img = render(sphere, "--mode toon --no-strokes");
    ASSERT_EQ(img.w, 160);
    std::map<std::array<unsigned char, 3>, int> colours;
    for (int y = 0; y < img.h; ++y)
        for (int x = 0; x < img.w; ++x) {
            const unsigned char* p = img.at(x, y);
            ++colours[{p[0], p[1], p[2]}];
        }
    EXPECT_EQ(colours.size(), 3u) << "background and two tones";
    EXPECT_EQ(colours.count({255, 255, 255}), 1u);
    for (const auto& [c, n] : colours) EXPECT_GT(n, 200) << int(c[0]);
}

/// Black pixels by distance from the image centre: a closed ring has black in every angle
/// sector; returns the mean ring width in pixels.
double ringWidth(const Image& img, bool& closed) {
    const double cx = 0.5 * img.w, cy = 0.5 * img.h;
    std::vector<int> sectors(36, 0);
    std::map<int, int> perSector;
    int black = 0;
    for (int y = 0; y < img.h; ++y)
        for (int x = 0; x < img.w; ++x) {
            if (!isBlack(img.at(x, y))) continue;
            ++black;
            const double a = std::atan2(y + 0.5 - cy, x + 0.5 - cx);
            ++sectors[std::min(35, int((a + M_PI) / (2 * M_PI) * 36))];
        }
    closed = std::all_of(sectors.begin(), sectors.end(), [](int n) { return n > 0; });
    // The ring's circumference is about 2 pi r; width = area / circumference.
    double r = 0, n = 0;
    for (int y = 0; y < img.h; ++y)
        for (int x = 0; x < img.w; ++x) {
            if (!isBlack(img.at(x, y))) continue;
            r += std::hypot(x + 0.5 - cx, y + 0.5 - cy);
            ++n;
        }
    return n > 0 ? black / (2 * M_PI * (r / n)) : 0.0;
}

/// The ring's width in each of 36 sectors around the image centre: its black pixels there
/// over the sector's arc at their mean radius.
std::vector<double> sectorWidths(const Image& img) {
    const double cx = 0.5 * img.w, cy = 0.5 * img.h;
    std::vector<double> count(36, 0.0), radius(36, 0.0);
    for (int y = 0; y < img.h; ++y)
        for (int x = 0; x < img.w; ++x) {
            if (!isBlack(img.at(x, y))) continue;
            const double a = std::atan2(y + 0.5 - cy, x + 0.5 - cx);
            const int s = std::min(35, int((a + M_PI) / (2 * M_PI) * 36));
            count[std::size_t(s)] += 1.0;
            radius[std::size_t(s)] += std::hypot(x + 0.5 - cx, y + 0.5 - cy);
        }
    std::vector<double> widths;
    for (int s = 0; s < 36; ++s) {
        const double r =
            count[std::size_t(s)] > 0 ? radius[std::size_t(s)] / count[std::size_t(s)] : 1.0;
        widths.push_back(count[std::size_t(s)] / (2 * M_PI * r / 36.0));
    }
    return widths;
}

// The curvature style (the default): a plane seen 75 degrees from its normal stays clear, where
// the threshold style blackens it whole, and a sphere's contour has one width all round
// (measured: 0.9% and 100% black; widths within 15% of their mean). Issue 14.
TEST_F(Viewer, ContoursFromTheViewCurvatureKeepGrazingFacesClearAndOneWidth) {
    const std::string plane = mDir.file("plane.vdb");
    ASSERT_EQ(test::runCli("make plane --half-width 4 -o " + plane).exitCode, 0);
    const std::string look = "--mode silhouette --no-strokes --elevation 15 --zoom 3 ";
    auto blackShare = [&](const Image& img) {
        int object = 0, black = 0;
        for (int y = 40; y < 120; ++y)
            for (int x = 40; x < 120; ++x) {
                if (isWhite(img.at(x, y))) continue;
                ++object;
                black += isBlack(img.at(x, y)) ? 1 : 0;
            }
        return object ? double(black) / object : 1.0;
    };
    EXPECT_LT(blackShare(render(plane, look)), 0.03);
    EXPECT_GT(blackShare(render(plane, look + "--silhouette-style threshold")), 0.9);

    const std::vector<double> w =
        sectorWidths(render(sphere, "--mode silhouette --silhouette-base white --no-strokes"));
    const double mean = std::accumulate(w.begin(), w.end(), 0.0) / double(w.size());
    EXPECT_GT(mean, 1.0);
    for (double x : w) EXPECT_LT(std::abs(x - mean), 0.4 * mean) << x << " vs " << mean;
    // A wider contour when asked for.
    const std::vector<double> wide = sectorWidths(
        render(sphere, "--mode silhouette --silhouette-base white --no-strokes --contour-width 5"));
    EXPECT_GT(std::accumulate(wide.begin(), wide.end(), 0.0) / double(wide.size()), 1.8 * mean);
}

TEST_F(Viewer, SilhouettesRingTheSphereAndWidenWithTheirThreshold) {
    bool closedThin = false, closedWide = false;
    const Image thin = render(
        sphere,
        "--mode silhouette --silhouette-base white --no-strokes --silhouette-threshold 0.05");
    const Image wide =
        render(sphere,
               "--mode silhouette --silhouette-base white --no-strokes --silhouette-threshold 0.3");
    const double wThin = ringWidth(thin, closedThin), wWide = ringWidth(wide, closedWide);
    EXPECT_TRUE(closedThin);
    EXPECT_TRUE(closedWide);
    EXPECT_GT(wThin, 0.5);
    EXPECT_GT(wWide, 1.8 * wThin) << wThin << " vs " << wWide;
    // Inside the ring it is white: the centre pixel.
    EXPECT_TRUE(isWhite(thin.at(80, 80)));
}

TEST_F(Viewer, StrokesAloneShowFrontAndBackColours) {
    const Image img = render(torus, "--mode none --strokes " + strokes);
    int blue = 0, yellow = 0;
    for (int y = 0; y < img.h; ++y)
        for (int x = 0; x < img.w; ++x) {
            const unsigned char* p = img.at(x, y);
            if (p[2] > p[0] + 60 && p[2] > p[1] + 40) ++blue;    // front colour
            if (p[0] > p[2] + 60 && p[1] > p[2] + 60) ++yellow;  // back colour
        }
    EXPECT_GT(blue, 300);
    EXPECT_GT(yellow, 100);
}

TEST_F(Viewer, WhiteHidesStrokesOnTheBack) {
    const Image img = render(torus, "--mode white --strokes " + strokes);
    int dark = 0, yellow = 0;
    for (int y = 0; y < img.h; ++y)
        for (int x = 0; x < img.w; ++x) {
            const unsigned char* p = img.at(x, y);
            if (p[0] > p[2] + 60 && p[1] > p[2] + 60) ++yellow;
            if (p[0] < 100 && p[1] < 100 && p[2] < 100) ++dark;
        }
    EXPECT_GT(dark, 300) << "front strokes are drawn";
    EXPECT_EQ(yellow, 0) << "no back-facing stroke shows through";
    // Seen from straight above, the torus hole is empty: no stroke or surface there.
    const Image top = render(torus, "--mode white --strokes " + strokes + " --elevation 89");
    EXPECT_TRUE(isWhite(top.at(80, 80)));
}

TEST_F(Viewer, CameraChangesThePictureAndSameInputSameBytes) {
    const std::string a = mDir.file("a.png"), b = mDir.file("b.png"), c = mDir.file("c.png");
    const std::string base = torus + " --size 128x128 --quiet --mode phong --strokes " + strokes;
    ASSERT_EQ(runView(base + " --render " + a).exitCode, 0);
    ASSERT_EQ(runView(base + " --render " + b).exitCode, 0);
    ASSERT_EQ(runView(base + " --azimuth 75 --render " + c).exitCode, 0);
    EXPECT_EQ(readBytes(a), readBytes(b));
    EXPECT_NE(readBytes(a), readBytes(c));
}

/// Two spheres of different sizes, neither at the centre of the other (no symmetry a flip
/// or a turn could hide), written to @a path; with @a flipZ, mirrored in z.
void writeTwoSpheres(const std::string& path, bool flipZ) {
    const float z = flipZ ? -1.f : 1.f;
    auto a = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(
        10.f, openvdb::Vec3f(0.f, 0.f, 0.f * z), 1.f, 3.f);
    auto b = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(
        5.f, openvdb::Vec3f(9.f, 4.f, 10.f * z), 1.f, 3.f);
    openvdb::tools::csgUnion(*a, *b);
    a->setName("spheres");
    openvdb::io::File(path).write({a});
}

/// The share of pixels of @a a and @a b, the same size, whose colours differ by more than
/// @a tolerance in a channel, with @a b read through @a map (x, y) -> (x', y').
template <typename Map>
double differing(const Image& a, const Image& b, Map map, int tolerance = 40) {
    int n = 0, total = 0;
    for (int y = 0; y < a.h; ++y)
        for (int x = 0; x < a.w; ++x) {
            int bx = x, by = y;
            map(bx, by);
            if (bx < 0 || by < 0 || bx >= b.w || by >= b.h) continue;
            ++total;
            const unsigned char *p = a.at(x, y), *q = b.at(bx, by);
            for (int c = 0; c < 3; ++c)
                if (std::abs(int(p[c]) - int(q[c])) > tolerance) {
                    ++n;
                    break;
                }
        }
    return total ? double(n) / total : 1.0;
}

// Issue 16: --roll 180 is the default picture upside down; --up 0 0 -1 on a volume is the
// default view of it flipped in z, mirrored left to right (a flip is no turn) with the
// azimuth about -z; --pan slides the picture by fractions of the page.
TEST_F(Viewer, RollUpAndPanTurnFlipAndSlideThePicture) {
    initialize();
    const std::string scene = mDir.file("two.vdb"), flipped = mDir.file("flipped.vdb");
    writeTwoSpheres(scene, false);
    writeTwoSpheres(flipped, true);
    const std::string shading = "--no-strokes --mode phong --light -0.3 -0.8 0.5 ";
    const Image base = render(scene, shading);
    ASSERT_EQ(base.w, 160);
    const Image rolled = render(scene, shading + "--roll 180");
    EXPECT_LT(differing(rolled, base, [](int& x, int& y) { x = 159 - x, y = 159 - y; }), 0.01);
    EXPECT_GT(differing(rolled, base, [](int&, int&) {}), 0.05);  // it did turn

    const Image upside = render(flipped,
                                "--no-strokes --mode phong --light -0.3 -0.8 -0.5 "
                                "--up 0 0 -1 --azimuth 30");
    const Image mirror = render(scene, shading + "--azimuth -30");
    EXPECT_LT(differing(upside, mirror, [](int& x, int&) { x = 159 - x; }), 0.01);
    EXPECT_GT(differing(upside, mirror, [](int&, int&) {}), 0.05);

    const Image panned = render(scene, shading + "--pan 0.25 0.125");
    // The view moves right by 40 px and up by 20: the picture slides left and down.
    EXPECT_LT(differing(panned, base, [](int& x, int& y) { x += 40, y -= 20; }), 0.01);
    EXPECT_GT(differing(panned, base, [](int&, int&) {}), 0.05);
}

// --crop cuts the volume as vdb_hatch's does (HatchCli.CropRemovesTheCornersAndNoStroke...):
// half a sphere is another picture, and a crop around it all is the same one.
// Ridges and valleys traced at start-up (--lines) are drawn with the strokes, and --no-lines
// hides them again (issue 14).
TEST_F(Viewer, RidgesAndValleysShowAndHide) {
    const std::string box = mDir.file("box.vdb");
    ASSERT_EQ(test::runCli("make rounded-box --half-width 5 -o " + box).exitCode, 0);
    const std::string look = "--mode white --max-strokes 1 --no-cross ";
    const Image plain = render(box, look);
    const Image lines = render(box, look + "--lines ridges,valleys");
    const Image hidden = render(box, look + "--lines ridges,valleys --no-lines");
    EXPECT_GT(differing(lines, plain, [](int&, int&) {}), 0.01);
    EXPECT_EQ(differing(hidden, plain, [](int&, int&) {}), 0.0);
}

// --suggestive adds the suggestive contours found for the view (the torus's inner ones seen
// from 30 degrees above) to the strokes on screen.
TEST_F(Viewer, SuggestiveContoursShowWhenAskedFor) {
    // One stroke traced, so that the contours are all there is to see in white mode.
    const std::string look = "--mode white --elevation 30 --max-strokes 1 ";
    const Image plain = render(torus, look);
    const Image with = render(torus, look + "--suggestive");
    EXPECT_GT(differing(with, plain, [](int&, int&) {}), 0.0005);
}

TEST_F(Viewer, CropCutsTheVolume) {
    const std::string shading = "--no-strokes --mode phong --frame active ";
    const Image base = render(sphere, shading);
    const Image half = render(sphere, shading + "--crop -100 -100 -100 0 100 100");
    const Image all = render(sphere, shading + "--crop -100 -100 -100 100 100 100");
    EXPECT_GT(differing(half, base, [](int&, int&) {}), 0.05);
    EXPECT_EQ(differing(all, base, [](int&, int&) {}), 0.0);
}

TEST_F(Viewer, EveryModeRendersAndBadOptionsAreUsageErrors) {
    for (const char* mode : {"phong", "toon", "silhouette", "white", "dvr", "none"}) {
        const Image img = render(torus, std::string("--mode ") + mode + " --strokes " + strokes);
        EXPECT_EQ(img.w, 160) << mode;
    }
    for (const char* args : {"--mode cartoon",
                             "--size 10x10",
                             "--size abc",
                             "--zoom 0",
                             "--silhouette-base grey",
                             "--background nan 0 1",
                             "--background 1 0 2",
                             "--background 1 0",
                             "--iso nan",
                             "--light 0 0 0",
                             "--light nan 0 1",
                             "--density nan",
                             "--density -1",
                             "--width nan",
                             "--width -3",
                             "--roll inf",
                             "--up 0 0 0",
                             "--up nan 0 1",
                             "--pan 0.1",
                             "--frame box",
                             "--crop 1 0 0 0 1 1",
                             "--crop 0 0 0",
                             "--lines bumps",
                             "--silhouette-style soft",
                             "--contour-width 0",
                             "--bogus"}) {
        const auto r = runView(torus + " --render " + mDir.file("x.png") + " " + args);
        EXPECT_EQ(r.exitCode, 2) << args << ": " << r.output;
    }
    EXPECT_FALSE(test::fileExists(mDir.file("x.png")));
    const auto missing = runView(mDir.file("absent.vdb") + " --render " + mDir.file("y.png"));
    EXPECT_EQ(missing.exitCode, 3) << missing.output;
    // Strokes traced on another volume are refused, as draw refuses them (issue 18, row 12).
    const auto foreign =
        runView(sphere + " --strokes " + strokes + " --render " + mDir.file("z.png"));
    EXPECT_EQ(foreign.exitCode, 3) << foreign.output;
    EXPECT_TRUE(contains(foreign.output, "traced on another grid")) << foreign.output;
    EXPECT_FALSE(test::fileExists(mDir.file("z.png")));
}

TEST_F(Viewer, RendersTheSurfaceTheStrokesAreTracedOnUnlessAskedForTheRawVoxels) {
    // An 8-bit slab (32 x 32 x 24, values 0 or 200) and one lone 255 voxel beside it: the
    // hatching kernel (gauss:1 for integer data) smooths the voxel far under the iso-value
    // 100, trilinear interpolation does not. The background shows which pixels the surface
    // covers: the speck, and the slab's unrounded edges, only in the raw render.
    std::string bytes(32 * 32 * 24, '\0');
    for (int z = 4; z < 12; ++z)
        for (int y = 4; y < 28; ++y)
            for (int x = 4; x < 28; ++x) bytes[std::size_t((z * 32 + y) * 32 + x)] = char(200);
    bytes[std::size_t((18 * 32 + 16) * 32 + 16)] = char(255);
    const std::string nrrd = mDir.file("speck.nrrd");
    test::writeFile(nrrd,
                    "NRRD0004\ntype: unsigned char\ndimension: 3\nsizes: 32 32 24\n"
                    "encoding: raw\n\n" +
                        bytes);
    auto covered = [](const Image& img) {
        std::size_t n = 0;
        for (int y = 0; y < img.h; ++y)
            for (int x = 0; x < img.w; ++x) {
                const unsigned char* p = img.at(x, y);
                n += !(p[0] == 255 && p[1] == 0 && p[2] == 255);
            }
        return n;
    };
    const std::string args = "--iso 100 --no-strokes --background 1 0 1 --elevation 60";
    const Image reconstructed = render(nrrd, args), raw = render(nrrd, args + " --raw-voxels");
    const unsigned char* corner = reconstructed.at(0, 0);
    EXPECT_TRUE(corner[0] == 255 && corner[1] == 0 && corner[2] == 255) << "the background";
    EXPECT_GT(covered(reconstructed), 1000u) << "the slab";
    EXPECT_GT(covered(raw), covered(reconstructed)) << "the speck, raw only";
}

/// The fraction of @a a's ink pixels (darker than mid-grey) with ink in @a b within @a radius.
double inkCovered(const Image& a, const Image& b, int radius) {
    auto ink = [](const Image& img, int x, int y) {
        const unsigned char* p = img.at(x, y);
        return p[0] + p[1] + p[2] < 3 * 170;
    };
    std::size_t total = 0, covered = 0;
    for (int y = 0; y < a.h; ++y)
        for (int x = 0; x < a.w; ++x) {
            if (!ink(a, x, y)) continue;
            ++total;
            bool found = false;
            for (int dy = -radius; dy <= radius && !found; ++dy)
                for (int dx = -radius; dx <= radius && !found; ++dx) {
                    const int u = x + dx, v = y + dy;
                    found = u >= 0 && v >= 0 && u < b.w && v < b.h && ink(b, u, v);
                }
            covered += found;
        }
    return total ? double(covered) / double(total) : 0.0;
}

TEST_F(Viewer, DrawingShowsWhatTheDepthTestedRenderShows) {
    // The same camera and line width: `vdb_hatch draw` (CPU ray marching, vectors) against the
    // viewer's white mode (GPU depth test), both at 300x300.
    const std::string view = mDir.file("view.png"), drawing = mDir.file("drawing.png");
    const std::string camera = " --size 300x300 --azimuth 30 --elevation 15 --width 1.5";
    const auto v = runView(torus + " --quiet --mode white --strokes " + strokes + camera +
                           " --render " + view);
    ASSERT_EQ(v.exitCode, 0) << v.output;
    const auto d = test::runCli("draw " + strokes + " --volume " + torus + camera +
                                " --light-width 1 --no-silhouettes --quiet -o " + drawing);
    ASSERT_EQ(d.exitCode, 0) << d.output;
    const Image a = readPng(view), b = readPng(drawing);
    ASSERT_EQ(a.w, 300);
    ASSERT_EQ(b.w, 300);
    // Tolerance: each picture's ink has the other's within 1 px (pixel centres versus
    // antialiased coverage, and bisected versus per-pixel split points), for 98% of pixels.
    EXPECT_GT(inkCovered(b, a, 1), 0.98) << "drawn where the viewer shows nothing";
    EXPECT_GT(inkCovered(a, b, 1), 0.98) << "the viewer shows what the drawing lacks";
}

TEST_F(Viewer, DrawOptionWritesWhatVdbHatchDrawWrites) {
    const std::string fromView = mDir.file("view.svg"), fromDraw = mDir.file("draw.svg");
    const std::string camera = " --size 240x180 --azimuth 50 --elevation 25 --zoom 1.2";
    const auto v = runView(torus + " --quiet --strokes " + strokes + camera + " --render " +
                           mDir.file("view.png") + " --draw " + fromView);
    ASSERT_EQ(v.exitCode, 0) << v.output;
    const auto d =
        test::runCli("draw " + strokes + " --volume " + torus + camera + " --quiet -o " + fromDraw);
    ASSERT_EQ(d.exitCode, 0) << d.output;
    EXPECT_GT(readBytes(fromView).size(), 1000u);
    EXPECT_EQ(readBytes(fromView), readBytes(fromDraw));
    // An unnamed grid (NRRD) is named by its file in both titles.
    const std::string nrrd = mDir.file("t.nrrd"), nrrdStrokes = mDir.file("t.strokes");
    ASSERT_EQ(test::runCli("make torus --half-width 5 -o " + nrrd).exitCode, 0);
    ASSERT_EQ(test::runCli("hatch " + nrrd + " --iso 0 --quiet -o " + nrrdStrokes).exitCode, 0);
    ASSERT_EQ(runView(nrrd + " --quiet --strokes " + nrrdStrokes + camera + " --draw " + fromView)
                  .exitCode,
              0);
    ASSERT_EQ(test::runCli("draw " + nrrdStrokes + " --volume " + nrrd + camera + " --quiet -o " +
                           fromDraw)
                  .exitCode,
              0);
    EXPECT_TRUE(contains(readBytes(fromView), "<title>t.nrrd at iso 0</title>"));
    EXPECT_EQ(readBytes(fromView), readBytes(fromDraw));
    const auto bad =
        runView(torus + " --render " + mDir.file("x.png") + " --draw " + mDir.file("x.eps"));
    EXPECT_EQ(bad.exitCode, 2) << bad.output;
    EXPECT_FALSE(test::fileExists(mDir.file("x.png")));
}

TEST_F(Viewer, ActiveTilesAndObjectsFarApartGetABoundedBrick) {
    // Issue 18, rows 7 and 8: the brick over the active box averaged every voxel of it, and
    // hung in Renderer::setVolume on a 4096^3 root tile or on two tori 3e8 voxels apart. Now
    // each texel reads at most 8 voxels and the brick has at most 32 texels per stored voxel.
    const std::string tiles = mDir.file("tiles.vdb"), apart = mDir.file("apart.vdb");
    test::writeTorusWithActiveTiles(tiles);
    test::writeTwoToriApart(apart, 300000000);
    for (const std::string& volume : {tiles, apart}) {
        const std::string png = mDir.file("far.png");
        const auto r = test::runCommand("timeout 120 " + std::string(VDBHATCH_VIEW) + " " + volume +
                                        " --size 160x160 --no-strokes --render " + png);
        ASSERT_EQ(r.exitCode, 0) << volume << ": " << r.output;
        const std::size_t at = r.output.find("MiB");
        ASSERT_NE(at, std::string::npos) << r.output;
        const std::size_t from = r.output.rfind(", ", at);
        EXPECT_LT(std::stod(r.output.substr(from + 2, at - from - 2)), 64.0) << r.output;
        EXPECT_EQ(readPng(png).w, 160);
    }
}

TEST_F(Viewer, TheAtlasRendersWhatTheDenseBrickRenders) {
    // Issue 15, item 5: where both fit, the brick atlas (the 8^3 blocks that vary, each with
    // its apron, and a table) gives the dense brick's picture. They read the same 16-bit
    // samples and march the same lattice along each ray, so only rounding differs; measured
    // here: at most 1 level on any channel, on a few pixels in 25600.
    const std::string density = mDir.file("ellipsoid.nrrd");
    ASSERT_EQ(test::runCli("make ellipsoid --form density8 --axes 20 14 9 --center 3.5 -2 1 -o " +
                           density)
                  .exitCode,
              0);
    const std::vector<std::pair<std::string, std::string>> scenes = {
        {torus, "--strokes " + strokes}, {sphere, "--no-strokes"}, {density, "--no-strokes"}};
    for (const auto& [volume, extra] : scenes) {
        for (const char* mode : {"phong", "toon", "silhouette", "white", "dvr", "none"}) {
            const std::string args = extra + " --mode " + mode + " --azimuth 35";
            const Image dense = render(volume, args + " --volume-texture dense");
            const Image atlas = render(volume, args + " --volume-texture atlas");
            EXPECT_EQ(dense.rgb.size(), atlas.rgb.size());
            EXPECT_LE(differing(
                          dense, atlas, [](int&, int&) {}, 16),
                      0.002)
                << volume << " " << mode;
        }
    }
    const auto r = runView(density + " --no-strokes --size 64x64 --volume-texture atlas --render " +
                           mDir.file("a.png"));
    EXPECT_TRUE(contains(r.output, "atlas of ")) << r.output;
    EXPECT_TRUE(contains(r.output, "(factor 1)")) << r.output;
    // In dvr, value and normal come from a gradient texture in the value texture's layout
    // (the comparison above covers it for both); it is built only where the budget holds it
    // beside the volume's textures, else the six-fetch normals serve.
    const auto dvr =
        runView(density + " --no-strokes --size 64x64 --mode dvr --render " + mDir.file("d.png"));
    EXPECT_TRUE(contains(dvr.output, "(factor 1)")) << dvr.output;
    EXPECT_TRUE(contains(dvr.output, "; dvr gradients ")) << dvr.output;
    const auto tight = runView(density +
                               " --no-strokes --size 64x64 --mode dvr --gpu-memory 300K "
                               "--render " +
                               mDir.file("d.png"));
    EXPECT_TRUE(contains(tight.output, "brick ")) << tight.output;
    EXPECT_TRUE(contains(tight.output, "(factor 1)")) << tight.output;
    EXPECT_FALSE(contains(tight.output, "gradients")) << tight.output;
}

TEST_F(Viewer, AVolumeBeyondOneBrickRendersAtFullResolutionThroughTheAtlas) {
    // Two tori 600 voxels apart: their dense brick takes 4.2 MB, the atlas of the blocks that
    // vary about 2 MB. Under --gpu-memory 3M the brick (at most half) would be downsampled;
    // by default the atlas takes its place at factor 1 and shows what the full brick shows.
    const std::string apart = mDir.file("apart.vdb");
    test::writeTwoToriApart(apart, 600);
    const std::string png = mDir.file("apart.png"), full = mDir.file("full.png");
    const auto r = runView(apart + " --no-strokes --size 160x160 --gpu-memory 3M --render " + png);
    ASSERT_EQ(r.exitCode, 0) << r.output;
    EXPECT_TRUE(contains(r.output, "atlas of ")) << r.output;
    EXPECT_TRUE(contains(r.output, "(factor 1)")) << r.output;
    const auto dense =
        runView(apart + " --no-strokes --size 160x160 --gpu-memory 16M --render " + full);
    ASSERT_EQ(dense.exitCode, 0) << dense.output;
    EXPECT_TRUE(contains(dense.output, "brick ")) << dense.output;
    EXPECT_TRUE(contains(dense.output, "(factor 1)")) << dense.output;
    const Image a = readPng(png), b = readPng(full);
    int object = 0;
    for (int y = 0; y < b.h; ++y)
        for (int x = 0; x < b.w; ++x) object += !isWhite(b.at(x, y));
    EXPECT_GT(object, 300) << "both tori show";
    EXPECT_EQ(a.rgb.size(), b.rgb.size());
    EXPECT_LE(differing(
                  a, b, [](int&, int&) {}, 16),
              0.002);
    // Forced dense under the same budget: downsampled, and said so.
    const auto low = runView(apart +
                             " --no-strokes --size 160x160 --gpu-memory 3M "
                             "--volume-texture dense --render " +
                             png);
    ASSERT_EQ(low.exitCode, 0) << low.output;
    EXPECT_TRUE(contains(low.output, "(factor 2)")) << low.output;
    // Bad choices are usage errors.
    EXPECT_EQ(runView(apart + " --volume-texture sparse --render " + png).exitCode, 2);
    EXPECT_EQ(runView(apart + " --gpu-memory lots --render " + png).exitCode, 2);
}

// The surface the viewer shows is the kernel's reconstruction, a copy of the grid: one that
// would pass --memory-limit is refused with exit 3, naming --raw-voxels, before it is made
// (foot at 2048^3 was killed by the system, holding 24 GB, before this check). Limits rise
// from under the loaded volume to past both, so one of them falls between.
TEST_F(Viewer, AReconstructionPastTheMemoryLimitIsRefused) {
    // 128^3 random bytes: a grid of about 16 MiB, every leaf full.
    std::string bytes(std::size_t(128) * 128 * 128, '\0');
    std::uint32_t state = 12345;
    for (char& c : bytes) {
        state = state * 1664525u + 1013904223u;
        c = char(1 + (state >> 24) % 250);
    }
    const std::string noise = mDir.file("noise.nrrd");
    test::writeFile(
        noise,
        "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 128 128 128\nencoding: raw\n\n" + bytes);
    bool refused = false, rendered = false;
    for (int mib = 16; mib <= 1024 && !rendered; mib += 8) {
        const std::string png = mDir.file("noise.png");
        const auto r = runView(noise + " --iso 128 --no-strokes --size 64x64 --quiet --render " +
                               png + " --memory-limit " + std::to_string(mib) + "M");
        if (r.exitCode == 0) {
            rendered = true;
            continue;
        }
        EXPECT_EQ(r.exitCode, 3) << mib << "M: " << r.output;
        EXPECT_FALSE(test::fileExists(png)) << mib << "M";
        if (contains(r.output, "reconstructed surface")) {
            refused = true;
            EXPECT_TRUE(contains(r.output, "--raw-voxels")) << r.output;
            // The voxels as they are need no copy.
            const auto raw = runView(noise + " --iso 128 --no-strokes --size 64x64 --quiet " +
                                     "--raw-voxels --render " + png + " --memory-limit " +
                                     std::to_string(mib) + "M");
            EXPECT_EQ(raw.exitCode, 0) << raw.output;
            std::filesystem::remove(png);
        }
    }
    EXPECT_TRUE(refused);
    EXPECT_TRUE(rendered);
}

TEST_F(Viewer, MissingEglIsAClearErrorNotACrash) {
    // No EGL vendor library: GLVND finds no driver.
    const auto r = test::runCommand("__EGL_VENDOR_LIBRARY_FILENAMES=/nonexistent.json " +
                                    std::string(VDBHATCH_VIEW) + " " + torus +
                                    " --no-strokes --render " + mDir.file("z.png"));
    EXPECT_EQ(r.exitCode, 5) << r.output;
    EXPECT_TRUE(contains(r.output, "cannot create a headless OpenGL context")) << r.output;
    EXPECT_FALSE(test::fileExists(mDir.file("z.png")));
}

}  // namespace
}  // namespace vdbhatch

namespace vdbhatch {
namespace {

TEST_F(Viewer, WindowOpensDrawsAndClosesUnderXvfb) {
    // The interactive path with a real GLFW window on a virtual X server.
    if (test::runCommand("command -v xvfb-run").exitCode != 0)
        GTEST_SKIP() << "xvfb-run not installed";
    const auto r =
        test::runCommand("xvfb-run -a -s '-screen 0 800x600x24' " + std::string(VDBHATCH_VIEW) +
                         " " + torus + " --size 320x240 --frames 5");
    EXPECT_EQ(r.exitCode, 0) << r.output;
    EXPECT_TRUE(contains(r.output, "(factor 1)")) << "the start-up summary: " << r.output;
    // Without a display the window path says so and exits 5.
    const auto none = test::runCommand("env -u DISPLAY -u WAYLAND_DISPLAY " +
                                       std::string(VDBHATCH_VIEW) + " " + torus + " --frames 1");
    EXPECT_EQ(none.exitCode, 5) << none.output;
    EXPECT_TRUE(contains(none.output, "cannot open a window")) << none.output;
}

}  // namespace
}  // namespace vdbhatch
