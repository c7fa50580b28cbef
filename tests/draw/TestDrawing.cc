// Vector drawings: hidden-line removal judged against the analytic torus (no drawn point on
// the hidden side, every clearly visible point drawn), the SVG checked by a real XML parser,
// empty input, bad input, determinism, and the simplification and outline helpers.
#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <vdbhatch/draw/DrawingWriter.h>
#include <vdbhatch/draw/LineDrawing.h>
#include <vdbhatch/geometry/KernelChoice.h>
#include <vdbhatch/geometry/Shapes.h>
#include <vdbhatch/trace/Hatching.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>

#include "TestUtil.h"

namespace vdbhatch {
namespace {

using test::contains;

/// The torus R30 r12 as a level set, hatched with the defaults, and the camera the tests
/// look through: elevated so the near tube hides part of the far one.
struct TorusDrawing {
    Shape shape = Shape::parse("torus");
    Volume volume;
    StrokeSet strokes;
    Camera camera;
    openvdb::Vec3d eye;
    KernelSpec kernel;

    TorusDrawing() {
        ShapeGridOptions g;
        g.halfWidth = 5.0;
        volume.grid = makeLevelSet(shape, g);
        volume.name = "torus";
        volume.polarity = Polarity::LevelSet;
        HatchOptions h;
        h.kernel = kernel = defaultKernel(volume);
        h.trace = TraceOptions::forVolume(volume);
        strokes = hatchVolume(volume, 0.0, h);
        camera = aimCamera(*volume.grid, 0.0, CameraRequest::orbit(30.0, 15.0));
        const glm::dvec3 e = camera.eye();
        eye = openvdb::Vec3d(e.x, e.y, e.z);
    }

    DrawOptions options() const {
        DrawOptions o;
        o.kernel = kernel;
        o.width = o.height = 400;
        return o;
    }

    openvdb::Vec3d normal(const openvdb::Vec3d& p) const {
        openvdb::Vec3d g = shape.at(p).gradient;
        return g / g.length();
    }
    /// The deepest the segment from @a p (beyond @a skip voxels) to the eye goes into the
    /// torus: phi's minimum at quarter-voxel steps.
    double deepest(const openvdb::Vec3d& p, double skip) const {
        const openvdb::Vec3d d = eye - p;
        const double l = d.length();
        double lowest = 1e30;
        for (double s = skip; s < l; s += 0.25)
            lowest = std::min(lowest, shape.at(p + d * (s / l)).value);
        return lowest;
    }
};

const TorusDrawing& torus() {
    static const TorusDrawing t;
    return t;
}

TEST(Drawing, NoDrawnPointLiesOnTheHiddenSideOfTheAnalyticTorus) {
    const TorusDrawing& t = torus();
    DrawOptions o = t.options();
    o.tolerance = 1e-9;  // keep every point, to check each
    const Drawing d = drawStrokes(t.strokes, t.volume, t.camera, o);
    std::size_t drawn = 0, facingAway = 0, behind = 0;
    std::set<std::tuple<double, double, double>> drawnPoints;
    for (const auto* group : {&d.paths(LineKind::Hatch), &d.paths(LineKind::Cross)}) {
        for (const DrawnPath& p : *group) {
            for (const openvdb::Vec3d& x : p.world) {
                ++drawn;
                drawnPoints.insert({x[0], x[1], x[2]});
                const openvdb::Vec3d v = (t.eye - x) / (t.eye - x).length();
                // Split points are found to a 64th of a segment, where n.v crosses zero.
                if (t.normal(x).dot(v) < -0.05) ++facingAway;
                if (t.deepest(x, 1.5) < -0.25) ++behind;
            }
        }
    }
    EXPECT_GT(drawn, 2000u);
    EXPECT_LT(drawn, t.strokes.positions.size());  // the far side is not drawn
    EXPECT_EQ(facingAway, 0u);
    EXPECT_EQ(behind, 0u);

    // Every stroke point clearly in sight is drawn.
    std::size_t clear = 0, missed = 0;
    for (std::size_t i = 0; i < t.strokes.positions.size(); ++i) {
        const openvdb::Vec3d& x = t.strokes.positions[i];
        const openvdb::Vec3d v = (t.eye - x) / (t.eye - x).length();
        if (t.normal(x).dot(v) < 0.2 || t.deepest(x, 1.5) < 0.5) continue;
        ++clear;
        if (!drawnPoints.count({x[0], x[1], x[2]})) ++missed;
    }
    EXPECT_GT(clear, 1000u);
    EXPECT_LE(missed, clear / 200)
        << missed << " of " << clear << " clearly visible points not drawn";
}

TEST(Drawing, SilhouettesLieOnTheAnalyticContourAndInSight) {
    const TorusDrawing& t = torus();
    DrawOptions o = t.options();
    o.tolerance = 1e-9;
    const Drawing d = drawStrokes(t.strokes, t.volume, t.camera, o);
    ASSERT_FALSE(d.paths(LineKind::Silhouette).empty());
    std::size_t points = 0, offContour = 0, behind = 0, offSurface = 0;
    for (const DrawnPath& p : d.paths(LineKind::Silhouette)) {
        for (const openvdb::Vec3d& x : p.world) {
            ++points;
            const openvdb::Vec3d v = (t.eye - x) / (t.eye - x).length();
            if (std::abs(t.normal(x).dot(v)) > 0.1) ++offContour;
            if (std::abs(t.shape.at(x).value) > 0.1) ++offSurface;
            if (t.deepest(x + 0.25 * t.normal(x), 1.5) < -0.25) ++behind;
        }
    }
    EXPECT_GT(points, 200u);
    EXPECT_EQ(offContour, 0u);
    EXPECT_EQ(offSurface, 0u);
    EXPECT_EQ(behind, 0u);
    // The outer rim is one closed loop seen whole from above.
    EXPECT_TRUE(std::any_of(d.paths(LineKind::Silhouette).begin(),
                            d.paths(LineKind::Silhouette).end(),
                            [](const DrawnPath& p) { return p.closed && p.page.size() > 50; }));
}

// --lines-obj: the drawn lines in world space, which projected with the drawing's camera
// land on the drawing's page points (the SVG's) within half a pixel, grouped by kind.
TEST(Drawing, LinesObjProjectsOntoThePage) {
    const TorusDrawing& t = torus();
    const DrawOptions o = t.options();
    const Drawing d = drawStrokes(t.strokes, t.volume, t.camera, o);
    std::ostringstream out;
    writeLinesObj(out, d);
    std::istringstream in(out.str());
    std::string line;
    ASSERT_TRUE(std::getline(in, line));
    double ex, ey, ez;
    ASSERT_EQ(std::sscanf(line.c_str(), "# eye %lf %lf %lf", &ex, &ey, &ez), 3) << line;
    EXPECT_LT((openvdb::Vec3d(ex, ey, ez) - t.eye).length(), 1e-9);
    const glm::dmat4 vp = t.camera.viewProjection(double(o.width) / double(o.height));
    std::vector<openvdb::Vec3d> v;
    std::vector<std::string> groups;
    std::size_t lines = 0;
    double worst = 0.0;
    // Paths come in the drawing's layer order, one `l` each.
    std::vector<const DrawnPath*> paths;
    for (const LineKindInfo& k : lineKinds())
        for (const DrawnPath& p : d.paths(k.kind)) paths.push_back(&p);
    while (std::getline(in, line)) {
        if (line.rfind("g ", 0) == 0) groups.push_back(line.substr(2));
        if (line.rfind("v ", 0) == 0) {
            openvdb::Vec3d p;
            std::sscanf(line.c_str(), "v %lf %lf %lf", &p[0], &p[1], &p[2]);
            v.push_back(p);
        }
        if (line.rfind("l ", 0) == 0) {
            ASSERT_LT(lines, paths.size());
            const DrawnPath& path = *paths[lines++];
            std::istringstream idx(line.substr(2));
            std::size_t i, n = 0;
            while (idx >> i && n < path.page.size()) {
                openvdb::Vec2d page;
                ASSERT_TRUE(projectToPage(vp, o.width, o.height, v.at(i - 1), page));
                worst = std::max(worst, (page - path.page[n++]).length());
            }
            EXPECT_EQ(n, path.page.size());
        }
    }
    EXPECT_EQ(lines, paths.size());
    EXPECT_LT(worst, 0.5);
    // One group for each kind that has lines, in layer order.
    std::vector<std::string> expected;
    for (const LineKindInfo& k : lineKinds())
        if (!d.paths(k.kind).empty()) expected.push_back(k.name);
    EXPECT_EQ(groups, expected);
    EXPECT_GE(groups.size(), 3u);
}

TEST(Drawing, LinesAreCutAtThePageEdge) {
    const TorusDrawing& t = torus();
    const Camera close = aimCamera(*t.volume.grid, 0.0, CameraRequest::orbit(30.0, 30.0, 3.0));
    const Drawing d = drawStrokes(t.strokes, t.volume, close, t.options());
    ASSERT_GT(d.paths(LineKind::Hatch).size(), 100u);
    std::size_t nearEdge = 0;
    for (const auto* group :
         {&d.paths(LineKind::Hatch), &d.paths(LineKind::Cross), &d.paths(LineKind::Silhouette)}) {
        for (const DrawnPath& p : *group) {
            for (const openvdb::Vec2d& q : p.page) {
                // A 4 px margin, and the bisected cut within a fraction of a segment of it.
                EXPECT_TRUE(q[0] > -6.0 && q[1] > -6.0 && q[0] < d.width + 6.0 &&
                            q[1] < d.height + 6.0)
                    << q[0] << " " << q[1];
                nearEdge += q[0] < 0.0 || q[1] < 0.0 || q[0] > d.width || q[1] > d.height;
            }
        }
    }
    EXPECT_GT(nearEdge, 0u);  // the torus is cut by the page, not shrunk onto it
}

TEST(Drawing, SameBytesForAnyThreadCount) {
    const TorusDrawing& t = torus();
    auto svg = [&](int threads) {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
        std::ostringstream out;
        writeDrawing(out, drawStrokes(t.strokes, t.volume, t.camera, t.options()),
                     DrawingFormat::Svg);
        return out.str();
    };
    const std::string one = svg(1);
    EXPECT_EQ(one, svg(2));
    EXPECT_EQ(one, svg(3));
}

// A volume given up to the drawing is trimmed to what its surface reaches (a dense scan's
// leaves far from its surface go), and the drawing is the same bytes, suggestive contours and
// the contours' normals included: a noisy ball in a box of noise, dense as a scan is.
TEST(Drawing, AVolumeGivenUpIsTrimmedAndDrawsTheSameBytes) {
    const openvdb::FloatGrid::Ptr grid = test::noisyBallScan(96, openvdb::Vec3d(48.0));
    Volume volume;
    volume.grid = grid;
    volume.name = "ball";
    HatchOptions h;
    h.kernel = defaultKernel(volume);
    h.trace = TraceOptions::forVolume(volume);
    const StrokeSet strokes = hatchVolume(volume, 60.0, h);
    ASSERT_GT(strokes.strokes.size(), 10u);
    const Camera camera = aimCamera(*grid, 60.0, CameraRequest::orbit(30.0, 20.0));
    DrawOptions o;
    o.width = o.height = 300;
    o.kinds[lineKindIndex(LineKind::Suggestive)] = true;
    auto svg = [](const Drawing& d) {
        std::ostringstream out;
        writeDrawing(out, d, DrawingFormat::Svg);
        return out.str();
    };
    const Drawing whole = drawStrokes(strokes, volume, camera, o);
    EXPECT_EQ(whole.stats.trimmedLeaves, 0u);
    EXPECT_GT(whole.paths(LineKind::Silhouette).size(), 0u);
    const std::size_t leaves = grid->tree().leafCount();
    const Drawing trimmed = drawStrokes(strokes, std::move(volume), camera, o);
    EXPECT_GT(trimmed.stats.trimmedLeaves, leaves / 4);
    EXPECT_EQ(grid->tree().leafCount(), leaves - trimmed.stats.trimmedLeaves);
    EXPECT_EQ(svg(trimmed), svg(whole));
}

TEST(Drawing, SimplificationStaysWithinTolerance) {
    std::mt19937 rng(7);
    std::normal_distribution<double> noise(0.0, 0.3);
    std::vector<openvdb::Vec2d> page;
    std::vector<float> widths;
    for (int i = 0; i < 400; ++i) {
        page.emplace_back(i * 0.5, 20.0 * std::sin(i * 0.05) + noise(rng));
        widths.push_back(float(1.0 + 0.5 * std::sin(i * 0.02)));
    }
    for (double tol : {0.05, 0.2, 1.0}) {
        const std::vector<std::size_t> keep = simplifyPath(page, widths, tol);
        ASSERT_GE(keep.size(), 2u);
        EXPECT_EQ(keep.front(), 0u);
        EXPECT_EQ(keep.back(), page.size() - 1);
        EXPECT_LT(keep.size(), page.size());
        // Every dropped point lies within tol of the kept segment that spans it.
        for (std::size_t k = 1; k < keep.size(); ++k) {
            const openvdb::Vec3d a(page[keep[k - 1]][0], page[keep[k - 1]][1], widths[keep[k - 1]]);
            const openvdb::Vec3d b(page[keep[k]][0], page[keep[k]][1], widths[keep[k]]);
            for (std::size_t i = keep[k - 1] + 1; i < keep[k]; ++i) {
                const openvdb::Vec3d p(page[i][0], page[i][1], widths[i]);
                const double s = std::clamp((p - a).dot(b - a) / (b - a).lengthSqr(), 0.0, 1.0);
                EXPECT_LE((p - a - s * (b - a)).length(), tol + 1e-12);
            }
        }
    }
    // A straight line of constant width keeps its ends only.
    const std::vector<openvdb::Vec2d> line{{0, 0}, {1, 1}, {2, 2}, {3, 3}};
    EXPECT_EQ(simplifyPath(line, {1.f, 1.f, 1.f, 1.f}, 0.01).size(), 2u);
}

TEST(Drawing, OutlinesHoldTheLineWidth) {
    DrawnPath open;
    open.page = {{0, 0}, {10, 0}, {20, 0}};
    open.widths = {1.f, 2.f, 1.f};
    const auto rings = outlineRings(open);
    ASSERT_EQ(rings.size(), 1u);
    ASSERT_EQ(rings[0].size(), 6u);
    EXPECT_NEAR(std::abs(rings[0][1][1] - rings[0][4][1]), 2.0, 1e-12);  // full width at the middle
    DrawnPath loop = open;
    loop.page = {{0, 0}, {10, 0}, {10, 10}, {0, 10}};
    loop.widths = {1.f, 1.f, 1.f, 1.f};
    loop.closed = true;
    EXPECT_EQ(outlineRings(loop).size(), 2u);  // outer and inner ring
}

/// The points of SVG path data written as "M x y l dx dy ... z", absolute again.
std::vector<std::vector<openvdb::Vec2d>> parsePathData(const std::string& d) {
    std::vector<std::vector<openvdb::Vec2d>> rings;
    std::size_t i = 0;
    auto number = [&]() {
        std::size_t used = 0;
        const double v = std::stod(d.substr(i), &used);
        i += used;
        while (i < d.size() && d[i] == ' ') ++i;
        return v;
    };
    openvdb::Vec2d at(0.0);
    while (i < d.size()) {
        const char c = d[i++];
        if (c == 'M') {
            at[0] = number();
            at[1] = number();
            rings.push_back({at});
        } else if (c == 'l') {
            while (i < d.size() && d[i] != 'z' && d[i] != 'M') {
                const double dx = number(), dy = number();
                at += openvdb::Vec2d(dx, dy);
                rings.back().push_back(at);
            }
        } else if (c != 'z') {
            ADD_FAILURE() << "unexpected '" << c << "' in " << d;
            break;
        }
    }
    return rings;
}

TEST(Drawing, SvgPathDataHoldsTheOutlinesToAHundredthOfAPixel) {
    const TorusDrawing& t = torus();
    const Drawing d = drawStrokes(t.strokes, t.volume, t.camera, t.options());
    std::ostringstream out;
    writeDrawing(out, d, DrawingFormat::Svg);
    const std::string svg = out.str();
    // The paths in file order: hatches, cross-hatches, silhouettes.
    std::vector<std::vector<std::vector<openvdb::Vec2d>>> expected;
    for (const DrawnPath& p : d.paths(LineKind::Hatch)) expected.push_back(outlineRings(p));
    for (const DrawnPath& p : d.paths(LineKind::Cross)) expected.push_back(outlineRings(p));
    for (const DrawnPath& p : d.paths(LineKind::Silhouette)) expected.push_back({p.page});
    std::size_t at = 0, paths = 0;
    double worst = 0.0;
    while ((at = svg.find("<path d=\"", at)) != std::string::npos) {
        at += 9;
        const std::size_t end = svg.find('"', at);
        const auto rings = parsePathData(svg.substr(at, end - at));
        ASSERT_LT(paths, expected.size());
        const auto& want = expected[paths++];
        ASSERT_EQ(rings.size(), want.size());
        for (std::size_t r = 0; r < rings.size(); ++r) {
            ASSERT_EQ(rings[r].size(), want[r].size());
            for (std::size_t k = 0; k < rings[r].size(); ++k) {
                worst = std::max(worst, (rings[r][k] - want[r][k]).length());
            }
        }
    }
    EXPECT_EQ(paths, expected.size());
    EXPECT_GT(paths, 100u);
    EXPECT_LE(worst, 0.5e-2 * std::sqrt(2.0) + 1e-9);  // rounding to 1/100 px, never accumulated
}

TEST(Drawing, FormatsFromExtensions) {
    EXPECT_EQ(drawingFormatFor("a.SVG"), DrawingFormat::Svg);
    EXPECT_EQ(drawingFormatFor("a.pdf"), DrawingFormat::Pdf);
    EXPECT_EQ(drawingFormatFor("dir.x/a.png"), DrawingFormat::Png);
    EXPECT_TRUE(contains(test::errorMessage([] { drawingFormatFor("a.eps"); }, ErrorKind::Usage),
                         ".svg, .pdf or .png"));
}

// The command: files that parse, groups that are there, empty input, bad input.

std::string xpathCount(const std::string& svg, const std::string& id) {
    const auto r = test::runCommand("xmllint --xpath \"count(//*[local-name()='g'][@id='" + id +
                                    "']/*[local-name()='path'])\" " + svg);
    EXPECT_EQ(r.exitCode, 0) << r.output;
    return r.output;
}

TEST(DrawCli, SvgParsesAsXmlWithItsLayers) {
    test::TempDir dir;
    const auto& scene = test::torusScene();
    const std::string svg = dir.file("t.svg");
    const auto r = test::runCli("draw " + scene.strokes + " --volume " + scene.volume + " -o " +
                                svg + " --elevation 35 --size 300x200");
    ASSERT_EQ(r.exitCode, 0) << r.output;
    EXPECT_TRUE(contains(r.output, "silhouette paths"));
    const auto lint = test::runCommand("xmllint --noout " + svg);
    EXPECT_EQ(lint.exitCode, 0) << lint.output;
    EXPECT_GT(std::stoi(xpathCount(svg, "hatches")), 100);
    EXPECT_GT(std::stoi(xpathCount(svg, "cross-hatches")), 10);
    EXPECT_GE(std::stoi(xpathCount(svg, "silhouettes")), 2);
    const std::string text = test::readBytes(svg);
    EXPECT_TRUE(contains(text, "width=\"300\" height=\"200\" viewBox=\"0 0 300 200\""));
    EXPECT_TRUE(contains(text, "<title>torus at iso 0</title>"));

    // --no-silhouettes and --no-cross empty their layers, which stay.
    const auto bare = test::runCli("draw " + scene.strokes + " --volume " + scene.volume + " -o " +
                                   svg + " --no-silhouettes --no-cross --quiet");
    ASSERT_EQ(bare.exitCode, 0) << bare.output;
    EXPECT_EQ(std::stoi(xpathCount(svg, "silhouettes")), 0);
    EXPECT_EQ(std::stoi(xpathCount(svg, "cross-hatches")), 0);
    EXPECT_GT(std::stoi(xpathCount(svg, "hatches")), 100);
}

TEST(DrawCli, PdfAndPngAreWhatTheySayTheyAre) {
    test::TempDir dir;
    const auto& scene = test::torusScene();
    for (const char* name : {"t.pdf", "t.png"}) {
        const auto r = test::runCli("draw " + scene.strokes + " --volume " + scene.volume + " -o " +
                                    dir.file(name) + " --size 320x240 --quiet");
        ASSERT_EQ(r.exitCode, 0) << r.output;
    }
    const std::string pdf = test::readBytes(dir.file("t.pdf"));
    EXPECT_EQ(pdf.substr(0, 5), "%PDF-");
    EXPECT_NE(pdf.find("%%EOF", pdf.size() - 16), std::string::npos);
    const std::string png = test::readBytes(dir.file("t.png"));
    ASSERT_GT(png.size(), 24u);
    EXPECT_EQ(png.substr(1, 3), "PNG");
    auto be32 = [&](std::size_t at) {
        return (unsigned(std::uint8_t(png[at])) << 24) |
               (unsigned(std::uint8_t(png[at + 1])) << 16) |
               (unsigned(std::uint8_t(png[at + 2])) << 8) | unsigned(std::uint8_t(png[at + 3]));
    };
    EXPECT_EQ(be32(16), 320u);
    EXPECT_EQ(be32(20), 240u);
}

// The camera options mean what they mean in the viewer (the same Camera; TestCamera and
// Viewer.RollUpAndPanTurnFlipAndSlideThePicture hold the pictures) and the report says which
// were used. Turning the page keeps what is visible: the same lines, upside down.
TEST(DrawCli, CameraOptionsAreUsedAndReported) {
    test::TempDir dir;
    const auto& scene = test::torusScene();
    const std::string base = "draw " + scene.strokes + " --volume " + scene.volume + " --quiet ";
    const std::string plain = dir.file("plain.json"), turned = dir.file("turned.json");
    ASSERT_EQ(test::runCli(base + "-o " + dir.file("a.svg") + " --report " + plain).exitCode, 0);
    const auto r = test::runCli(base + "-o " + dir.file("b.svg") + " --report " + turned +
                                " --roll 180 --up 0 0 2 --pan 0 0 --frame surface");
    ASSERT_EQ(r.exitCode, 0) << r.output;
    const auto a = nlohmann::json::parse(test::readBytes(plain));
    const auto b = nlohmann::json::parse(test::readBytes(turned));
    EXPECT_EQ(b["camera"]["roll"], 180.0);
    EXPECT_EQ(b["camera"]["up"], nlohmann::json::parse("[0, 0, 2]"));
    EXPECT_EQ(b["camera"]["frame"], "surface");
    EXPECT_EQ(a["camera"]["roll"], 0.0);
    EXPECT_EQ(a["hatch_paths"], b["hatch_paths"]);
    EXPECT_EQ(a["silhouette_paths"], b["silhouette_paths"]);
    EXPECT_NE(test::readBytes(dir.file("a.svg")), test::readBytes(dir.file("b.svg")));
}

TEST(DrawCli, EmptyStrokeFileGivesAnEmptyValidDrawing) {
    test::TempDir dir;
    const auto& scene = test::torusScene();
    const std::string strokes = dir.file("none.strokes"), svg = dir.file("none.svg");
    ASSERT_EQ(test::runCli("hatch " + scene.volume + " --iso 100 --quiet -o " + strokes).exitCode,
              0);
    for (const std::string& out : {svg, dir.file("none.pdf"), dir.file("none.png")}) {
        const auto r = test::runCli("draw " + strokes + " --volume " + scene.volume + " -o " + out);
        ASSERT_EQ(r.exitCode, 0) << r.output;
        EXPECT_TRUE(contains(r.output, "0 hatches, 0 cross-hatches, 0 silhouette paths"));
    }
    EXPECT_EQ(test::runCommand("xmllint --noout " + svg).exitCode, 0);
    for (const char* id : {"hatches", "cross-hatches", "silhouettes"}) {
        EXPECT_EQ(std::stoi(xpathCount(svg, id)), 0) << id;
    }
}

TEST(DrawCli, BadInputGetsOneClearMessageAndNoFile) {
    test::TempDir dir;
    const auto& scene = test::torusScene();
    const std::string base = "draw " + scene.strokes + " --volume " + scene.volume + " ";
    struct Case {
        std::string args;
        int code;
        std::string message;
    };
    const std::string sphere = dir.file("sphere.vdb");
    ASSERT_EQ(test::runCli("make sphere -o " + sphere).exitCode, 0);
    const std::vector<Case> cases = {
        {base + "-o " + dir.file("a.eps"), 2, "use .svg, .pdf or .png"},
        {base + "-o " + dir.file("a.svg") + " --zoom 0", 2, "--zoom must be positive"},
        {base + "-o " + dir.file("a.svg") + " --size 10x10", 2, "--size must be WxH"},
        {base + "-o " + dir.file("a.svg") + " --roll nan", 2, "--roll must be finite"},
        {base + "-o " + dir.file("a.svg") + " --up 0 0 0", 2, "--up must be a finite vector"},
        {base + "-o " + dir.file("a.svg") + " --pan 0 inf", 2, "--pan must be finite"},
        {base + "-o " + dir.file("a.svg") + " --frame box", 2, "--frame must be surface or"},
        {base + "-o " + dir.file("a.svg") + " --tolerance -1", 2, "--tolerance must be positive"},
        {base + "-o " + dir.file("a.svg") + " --light 0 0 0", 2, "--light must be a non-zero"},
        {base + "-o " + dir.file("a.svg") + " --light-width 2", 2,
         "--light-width must be in (0, 1]"},
        {base + "-o " + dir.file("a.svg") + " --report " + dir.file("a.svg"), 2,
         "name the same file"},
        {base + "-o " + dir.file("no/a.svg"), 4, "does not exist"},
        {"draw " + scene.strokes + " --volume " + sphere + " -o " + dir.file("a.svg"), 3,
         "traced on another grid"},
        {"draw " + scene.volume + " --volume " + scene.volume + " -o " + dir.file("a.svg"), 3, ""},
        {"draw " + dir.file("missing.strokes") + " --volume " + scene.volume + " -o " +
             dir.file("a.svg"),
         3, "missing.strokes"},
    };
    for (const Case& c : cases) {
        const auto r = test::runCli(c.args);
        EXPECT_EQ(r.exitCode, c.code) << c.args << "\n" << r.output;
        EXPECT_TRUE(contains(r.output, c.message)) << c.args;
    }
    const auto left = test::listDir(dir.path());
    EXPECT_EQ(left, std::vector<std::string>{"sphere.vdb"});
}

}  // namespace
}  // namespace vdbhatch
