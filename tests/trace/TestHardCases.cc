// Hard cases end to end (docs/ROBUSTNESS.md): every one hatches and probes to completion with
// finite output and a sensible number of strokes, often zero; strokes do not change with the
// value scale, the index offset or the voxel shape where the shape is the same.
#include <gtest/gtest.h>
#include <openvdb/tools/ValueTransformer.h>
#include <vdbhatch/geometry/KernelChoice.h>
#include <vdbhatch/geometry/Probe.h>
#include <vdbhatch/geometry/Shapes.h>
#include <vdbhatch/io/VolumeFile.h>
#include <vdbhatch/trace/Hatching.h>
#include <vdbhatch/trace/StrokeFile.h>

#include <cmath>
#include <random>

#include "TestUtil.h"

using namespace vdbhatch;
using openvdb::Vec3d;

namespace {

StrokeSet hatch(const Volume& v, double iso, HatchingMode mode = HatchingMode::Tone) {
    HatchOptions o;
    o.kernel = defaultKernel(v);
    o.trace = TraceOptions::forVolume(v, mode);
    return hatchVolume(v, iso, o);
}

/// Finite positions, unit normals, texture coordinates in [-1, 1], strokes covering the
/// points, and a file that round-trips.
void expectWellFormed(const StrokeSet& s, const std::string& what) {
    std::size_t covered = 0;
    for (const Stroke& st : s.strokes) {
        EXPECT_EQ(st.first, covered) << what;
        covered += st.count;
    }
    EXPECT_EQ(covered, s.positions.size()) << what;
    for (std::size_t i = 0; i < s.positions.size(); ++i) {
        ASSERT_TRUE(std::isfinite(s.positions[i][0] + s.positions[i][1] + s.positions[i][2]))
            << what;
        ASSERT_NEAR(s.normals[i].length(), 1.f, 1e-4f) << what;
        ASSERT_LE(std::abs(s.texcoords[i]), 1.f) << what;
    }
    const auto bytes = encodeStrokeFile(s);
    EXPECT_EQ(decodeStrokeFile(bytes.data(), bytes.size(), what).strokes.size(), s.strokes.size());
}

/// Probes a lattice through the grid's active box: every output finite.
void expectFiniteProbes(const Volume& v, const std::string& what) {
    openvdb::CoordBBox box = v.grid->evalActiveVoxelBoundingBox();
    if (box.empty()) box = openvdb::CoordBBox(openvdb::Coord(-8), openvdb::Coord(8));
    std::vector<Vec3d> points;
    // Far outside too: two billion voxels away, where integer stencils would overflow.
    points.push_back(v.grid->indexToWorld(Vec3d(2.1e9, -2.1e9, 3e9)));
    for (int i = 0; i <= 4; ++i)
        for (int j = 0; j <= 4; ++j)
            for (int k = 0; k <= 4; ++k) {
                const Vec3d f(i / 4.0, j / 4.0, k / 4.0);
                const Vec3d ijk =
                    box.min().asVec3d() +
                    Vec3d(f[0] * box.dim()[0], f[1] * box.dim()[1], f[2] * box.dim()[2]);
                points.push_back(v.grid->indexToWorld(ijk));
            }
    for (const ProbeResult& r : probePoints(v, defaultKernel(v), points)) {
        const CurvatureSample& c = r.curvature;
        EXPECT_TRUE(std::isfinite(c.k1 + c.k2 + c.e1.sum() + c.e2.sum() + c.normal.sum())) << what;
        EXPECT_TRUE(std::isfinite(r.value + r.gradient.sum())) << what;
    }
}

Volume levelSet(const Shape& s, ShapeGridOptions g = {}) {
    return Volume{makeLevelSet(s, g), s.name(), Polarity::LevelSet};
}

/// The same grid with every value multiplied by @a scale.
Volume scaled(const Volume& v, float scale) {
    Volume out = v;
    out.grid = v.grid->deepCopy();
    openvdb::tools::foreach (
        out.grid->beginValueAll(),
        [scale](const openvdb::FloatGrid::ValueAllIter& it) { it.setValue(*it * scale); });
    out.grid->tree().root().setBackground(v.grid->background() * scale, false);
    return out;
}

}  // namespace

TEST(TestHardCases, ShapesWithoutDirectionsGiveFewOrNoStrokes) {
    // Sphere: umbilic everywhere; plane: flat; sheet: a one-voxel slab, flat on both sides.
    // Curvature hatching has nothing to follow there; tone hatching has the light's isophotes
    // and draws them, well formed.
    for (const char* name : {"sphere", "plane", "sheet"}) {
        Shape s = Shape::parse(name);
        if (s.kind == ShapeKind::Sheet) s.thickness = 0.5;
        const Volume v = levelSet(s);
        const StrokeSet set = hatch(v, 0.0, HatchingMode::Curvature);
        expectWellFormed(set, name);
        expectFiniteProbes(v, name);
        EXPECT_EQ(set.strokes.size(), 0u) << name;
        expectWellFormed(hatch(v, 0.0), name);
    }
}

TEST(TestHardCases, ConstantVolumeGivesNothing) {
    DenseVolume d;
    d.dims = {16, 16, 16};
    d.values.assign(d.voxelCount(), 7.f);
    const Volume v{gridFromDense(d, 7.f), "constant", Polarity::Density};
    for (double iso : {7.0, 6.5, 0.0}) {
        const StrokeSet set = hatch(v, iso);
        expectWellFormed(set, "constant");
        EXPECT_EQ(set.strokes.size(), 0u);
    }
    expectFiniteProbes(v, "constant");
}

TEST(TestHardCases, PureNoiseStaysBounded) {
    DenseVolume d;
    d.dims = {48, 48, 48};
    d.values.resize(d.voxelCount());
    std::mt19937 rng(7);
    std::uniform_int_distribution<int> byte(0, 255);
    for (float& x : d.values) x = float(byte(rng));
    const Volume v{gridFromDense(d, 0.f), "noise", Polarity::Density};
    const StrokeSet set = hatch(v, 127.5, HatchingMode::Curvature);
    expectWellFormed(set, "noise");
    expectFiniteProbes(v, "noise");
    // Noise has no curvature lines worth drawing; whatever survives is short and sparse.
    EXPECT_LT(set.strokes.size(), d.voxelCount() / 20);
    // Tone hatching draws noise's huge surface as it draws any other, evenly spaced: the
    // spacing bounds it.
    const StrokeSet toned = hatch(v, 127.5);
    expectWellFormed(toned, "noise, tone");
    EXPECT_LT(toned.positions.size(), d.voxelCount());
}

TEST(TestHardCases, ValueScaleDoesNotChangeTheStrokes) {
    const Volume base = levelSet(Shape::parse("torus"));
    for (HatchingMode mode : {HatchingMode::Tone, HatchingMode::Curvature})
        for (float scale : {1e30f, 1e-30f}) {
            const StrokeSet reference = hatch(base, 0.0, mode);
            ASSERT_GT(reference.strokes.size(), 500u);
            const StrokeSet set = hatch(scaled(base, scale), 0.0, mode);
            expectWellFormed(set, "scaled");
            // The same strokes to rounding: curvature, seeds, steps and offsets are all relative.
            const double ratio = double(set.strokes.size()) / double(reference.strokes.size());
            EXPECT_NEAR(ratio, 1.0, 0.02) << scale;
            const std::size_t n = std::min(set.positions.size(), reference.positions.size());
            std::size_t same = 0;
            for (std::size_t i = 0; i < n; ++i)
                same += (set.positions[i] - reference.positions[i]).length() < 1e-3;
            EXPECT_GT(double(same) / static_cast<double>(n), 0.9) << scale;
        }
}

/// Mean distance of stroke points to the torus @a t and mean angle of hatch chords to its
/// meridians, in voxels and degrees.
std::pair<double, double> torusErrors(const Shape& t, const StrokeSet& set) {
    double distance = 0.0, angle = 0.0;
    std::size_t points = 0, segments = 0;
    for (const Stroke& s : set.strokes) {
        for (std::uint32_t i = 0; i < s.count; ++i) {
            const Vec3d p = set.positions[s.first + i] - t.center;
            distance += std::abs(std::hypot(std::hypot(p[0], p[1]) - t.major, p[2]) - t.minor);
            ++points;
            if (i == 0 || s.kind != LineKind::Hatch) continue;
            const Vec3d a = set.positions[s.first + i - 1] - t.center;
            const Vec3d m = 0.5 * (a + p);
            const Vec3d phi = Vec3d(-m[1], m[0], 0).unit();
            angle += std::asin(std::min(1.0, std::abs((p - a).unit().dot(phi)))) * 180.0 / M_PI;
            ++segments;
        }
    }
    return {distance / static_cast<double>(std::max<std::size_t>(1, points)),
            angle / static_cast<double>(std::max<std::size_t>(1, segments))};
}

TEST(TestHardCases, FarFromTheOriginMatchesTheOrigin) {
    // Index offsets around a million voxels: other cells draw other seeds (the hash is of the
    // cell), so the arrangement differs; the count and the accuracy must not.
    Shape near = Shape::parse("torus");
    Shape far = near;
    far.center = Vec3d(1.0e6, -1.0e6, 2.0e6);
    const StrokeSet a = hatch(levelSet(near), 0.0);
    const StrokeSet b = hatch(levelSet(far), 0.0);
    expectWellFormed(b, "far");
    EXPECT_NEAR(double(b.strokes.size()) / double(a.strokes.size()), 1.0, 0.05);
    const auto ea = torusErrors(near, a), eb = torusErrors(far, b);
    EXPECT_LT(eb.first, 0.05);
    EXPECT_NEAR(eb.first, ea.first, 0.01);
    EXPECT_LT(eb.second, 0.05);
}

TEST(TestHardCases, AnisotropicVoxelsKeepWorldSpaceDirections) {
    const Shape torus = Shape::parse("torus");
    ShapeGridOptions g;
    g.voxelSize = Vec3d(1.0, 1.0, 2.0);  // CT slices twice as thick as pixels
    g.halfWidth = 5.0;
    const Volume v = levelSet(torus, g);
    const StrokeSet set = hatch(v, 0.0);
    expectWellFormed(set, "anisotropic");
    ASSERT_GT(set.strokes.size(), 200u);
    double angle = 0.0;
    std::size_t n = 0;
    for (const Stroke& s : set.strokes) {
        if (s.kind != LineKind::Hatch) continue;
        for (std::uint32_t i = 1; i < s.count; ++i) {
            const Vec3d a = set.positions[s.first + i - 1], b = set.positions[s.first + i];
            const Vec3d m = 0.5 * (a + b);
            const Vec3d phi = Vec3d(-m[1], m[0], 0).unit();
            angle += std::asin(std::min(1.0, std::abs((b - a).unit().dot(phi)))) * 180.0 / M_PI;
            ++n;
        }
    }
    EXPECT_LT(angle / static_cast<double>(n), 1.0) << "hatches leave the meridians";
}

TEST(TestHardCases, NonFiniteVoxelsInsideTheVolume) {
    // Library callers can hand over NaN and Inf (files are masked on load); strokes stay
    // finite and avoid them.
    Volume v = levelSet(Shape::parse("torus"));
    v.grid = v.grid->deepCopy();
    auto acc = v.grid->getAccessor();
    for (int i = -40; i <= 40; i += 3) {
        acc.setValue(openvdb::Coord(i, 0, 12), std::numeric_limits<float>::quiet_NaN());
        acc.setValue(openvdb::Coord(0, i, -12), std::numeric_limits<float>::infinity());
    }
    const StrokeSet set = hatch(v, 0.0);
    expectWellFormed(set, "nan");
    EXPECT_GT(set.strokes.size(), 100u);
    expectFiniteProbes(v, "nan");
}

TEST(TestHardCases, IsoValuesAtAndBeyondTheData) {
    const Shape torus = Shape::parse("torus");
    const Volume v{makeDensity8(torus), "torus8", Polarity::Density};
    // Outside the range, at its ends, and exactly on the plateau values 0 and 255.
    for (double iso : {-1.0, 0.0, 255.0, 300.0, 1e300, -1e300}) {
        const StrokeSet set = hatch(v, iso);
        expectWellFormed(set, "iso");
        EXPECT_EQ(set.strokes.size(), 0u) << iso;
    }
    for (double iso : {1.0, 254.0}) expectWellFormed(hatch(v, iso), "iso near the ends");
}

TEST(TestHardCases, RealVdbFilesFromOtherTools) {
    const std::string dir = test::sharedDataDir();
    if (dir.empty()) GTEST_SKIP() << "../shared/data not present";
    struct Case {
        const char* file;
        double iso;
    };
    for (const Case& c : {Case{"openvdb_cube.vdb", 0.0}, Case{"openvdb_icosahedron.vdb", 0.0},
                          Case{"elyg_fogTommy.vdb", 0.5}, Case{"zeno_res.vdb", 0.0},
                          Case{"zeno_sphere.vdb", 0.0}}) {
        const Volume v = loadVolume(dir + "/vdb/" + c.file, LoadOptions());
        const StrokeSet set = hatch(v, c.iso);
        expectWellFormed(set, c.file);
        expectFiniteProbes(v, c.file);
        EXPECT_LT(set.strokes.size(), 60000u) << c.file;
    }
}
