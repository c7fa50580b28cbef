// Stroke tracing: strokes follow known curvature lines, stay just outside the surface, stop
// where directions vanish, and come out the same for any thread count.
#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <vdbhatch/geometry/KernelChoice.h>
#include <vdbhatch/geometry/Shapes.h>
#include <vdbhatch/trace/Hatching.h>
#include <vdbhatch/trace/StrokeFile.h>

#include <cmath>

using namespace vdbhatch;
using openvdb::Vec3d;

namespace {

struct Traced {
    Shape shape;
    Volume volume;
    StrokeSet strokes;
    TraceStats stats;
};

/// The paper's curvature hatching, which this file tests (TestToneHatching.cc tests tone).
HatchOptions defaultOptions(const Volume& v) {
    HatchOptions o;
    o.kernel = defaultKernel(v);
    o.trace = TraceOptions::forVolume(v, HatchingMode::Curvature);
    return o;
}

Traced traceLevelSet(const std::string& name, const std::function<void(HatchOptions&)>& tweak = {},
                     double halfWidth = 5.0) {
    Traced t;
    t.shape = Shape::parse(name);
    ShapeGridOptions g;
    g.halfWidth = halfWidth;
    t.volume = Volume{makeLevelSet(t.shape, g), name, Polarity::LevelSet};
    HatchOptions o = defaultOptions(t.volume);
    if (tweak) tweak(o);
    HatchReport r;
    t.strokes = hatchVolume(t.volume, 0.0, o, &r);
    t.stats = r.traceStats;
    return t;
}

/// Unit direction around the torus/cylinder axis (z) at p: the parallel direction.
Vec3d azimuthal(const Vec3d& p) { return Vec3d(-p[1], p[0], 0.0).unit(); }

double degrees(double radians) { return radians * 180.0 / M_PI; }

/// Distance from p to the torus surface (R, r about the z axis).
double torusDistance(const Shape& s, const Vec3d& p) {
    const double rho = std::hypot(p[0], p[1]);
    return std::abs(std::hypot(rho - s.major, p[2]) - s.minor);
}

}  // namespace

TEST(TestTracer, TorusHatchesFollowMeridiansOnTheFrontSide) {
    const Traced t = traceLevelSet("torus");
    ASSERT_GT(t.strokes.strokes.size(), 1000u);
    double distance = 0.0, hatchAngle = 0.0, crossAngle = 0.0;
    std::size_t points = 0, hatchSegments = 0, crossSegments = 0;
    for (const Stroke& s : t.strokes.strokes) {
        for (std::uint32_t i = 0; i < s.count; ++i) {
            const Vec3d p = t.strokes.positions[s.first + i];
            EXPECT_GT(t.shape.at(p).value, 0.0) << "point inside the object";
            distance += torusDistance(t.shape, p);
            ++points;
            if (i == 0) continue;
            const Vec3d a = t.strokes.positions[s.first + i - 1];
            const Vec3d m = 0.5 * (a + p);
            // The chord between two points stays within 0.01 voxel of the front side too
            // (chord tolerance 0.02 against points 0.02 to 0.04 outside, less field error).
            EXPECT_GT(t.shape.at(m).value, -0.01) << "segment dips into the object at " << m;
            const Vec3d chord = (p - a).unit();
            const double off = std::abs(chord.dot(azimuthal(m)));  // meridian: 0
            if (s.kind == LineKind::Hatch) {
                hatchAngle += degrees(std::asin(std::min(1.0, off)));
                ++hatchSegments;
            } else {
                crossAngle += degrees(std::acos(std::min(1.0, off)));  // parallel: off = 1
                ++crossSegments;
            }
        }
    }
    EXPECT_LT(distance / static_cast<double>(points), 0.05);
    ASSERT_GT(hatchSegments, 0u);
    ASSERT_GT(crossSegments, 0u);
    EXPECT_LT(hatchAngle / static_cast<double>(hatchSegments), 1.0);
    EXPECT_LT(crossAngle / static_cast<double>(crossSegments), 1.0);
}

TEST(TestTracer, StrokesAroundTheTubeCloseWithoutDrift) {
    const Traced t = traceLevelSet("torus", [](HatchOptions& o) {
        o.trace.maxTurnDegrees = 180.0;
        o.trace.maxLength = 3.0 * 2.0 * M_PI * 12.0;  // room to go round
        o.trace.crossHatch = false;
        o.trace.maxSeeds = 200;
    });
    std::size_t closed = 0;
    for (const Stroke& s : t.strokes.strokes) {
        if (!s.closed) continue;
        ++closed;
        // A meridian circle lies in the plane through the axis and its seed.
        const Vec3d first = t.strokes.positions[s.first];
        const Vec3d plane = azimuthal(first);
        double worst = 0.0, length = 0.0;
        for (std::uint32_t i = 0; i < s.count; ++i) {
            const Vec3d p = t.strokes.positions[s.first + i];
            worst = std::max(worst, std::abs(p.dot(plane)));
            if (i) length += (p - t.strokes.positions[s.first + i - 1]).length();
        }
        const Vec3d last = t.strokes.positions[s.first + s.count - 1];
        length += (first - last).length();
        EXPECT_LT(worst, 0.1) << "drifted off the meridian plane";
        EXPECT_NEAR(length, 2.0 * M_PI * 12.0, 0.5);
    }
    EXPECT_GT(closed, 150u) << "most strokes should go round and close";
}

TEST(TestTracer, CylinderStrokesFollowItsCircles) {
    // A band wide enough to hold the whole inside: the cylinder is open at the box's ends,
    // where a narrow band's sign flood fill has no closed surface to go by.
    const Traced t = traceLevelSet(
        "cylinder", [](HatchOptions& o) { o.trace.crossHatch = false; }, 24.0);
    ASSERT_GT(t.strokes.strokes.size(), 50u);
    double worst = 0.0, radius = 0.0;
    std::size_t n = 0;
    for (const Stroke& s : t.strokes.strokes) {
        for (std::uint32_t i = 1; i < s.count; ++i) {
            const Vec3d a = t.strokes.positions[s.first + i - 1],
                        b = t.strokes.positions[s.first + i];
            worst = std::max(worst, degrees(std::asin(std::min(1.0, std::abs((b - a).unit()[2])))));
            radius += std::hypot(b[0], b[1]);
            ++n;
        }
    }
    EXPECT_LT(worst, 2.0);
    EXPECT_NEAR(radius / static_cast<double>(n), 20.0, 0.05);
}

TEST(TestTracer, SpheresAndPlanesGiveNoStrokes) {
    // Every point of a sphere is umbilic and a plane is flat: no direction to follow, so the
    // documented behaviour is no stroke at all.
    for (const char* name : {"sphere", "plane"}) {
        const Traced t = traceLevelSet(name);
        EXPECT_EQ(t.strokes.strokes.size(), 0u) << name;
        EXPECT_TRUE(t.strokes.positions.empty()) << name;
    }
}

TEST(TestTracer, SameStrokesForAnyThreadCountAndFieldMode) {
    for (FieldMode mode : {FieldMode::Cached, FieldMode::Exact}) {
        std::vector<unsigned char> reference;
        for (int threads : {1, 2, 3}) {
            tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
            const Traced t =
                traceLevelSet("ellipsoid", [&](HatchOptions& o) { o.trace.field = mode; });
            const std::vector<unsigned char> bytes = encodeStrokeFile(t.strokes);
            if (reference.empty()) {
                reference = bytes;
                EXPECT_GT(t.strokes.strokes.size(), 100u);
            } else {
                EXPECT_EQ(bytes, reference) << threads << " threads";
            }
        }
    }
}

TEST(TestTracer, ConesHoldEveryNormalAndTexcoordsSpanOne) {
    const Traced t = traceLevelSet("ellipsoid");
    ASSERT_FALSE(t.strokes.strokes.empty());
    for (const Stroke& s : t.strokes.strokes) {
        float lo = 1.f, hi = -1.f;
        bool seedSeen = false;
        for (std::uint32_t i = 0; i < s.count; ++i) {
            const openvdb::Vec3f n = t.strokes.normals[s.first + i];
            EXPECT_NEAR(n.length(), 1.f, 1e-5f);
            EXPECT_TRUE(s.cone.contains(n));
            const float tc = t.strokes.texcoords[s.first + i];
            if (i) {
                EXPECT_GT(tc, t.strokes.texcoords[s.first + i - 1]) << "texcoord not increasing";
            }
            lo = std::min(lo, tc);
            hi = std::max(hi, tc);
            seedSeen = seedSeen || tc == 0.f;
        }
        EXPECT_TRUE(seedSeen);
        EXPECT_NEAR(hi - lo, 1.f, 1e-5f);
    }
}

TEST(TestTracer, CrossHatchesOnlyWhereTheSurfaceFacesAwayFromTheLight) {
    const Vec3d light(0, 0, 1);
    const Traced t = traceLevelSet("torus", [&](HatchOptions& o) {
        o.trace.light = light;
        o.trace.crossAngleDegrees = 100.0;
    });
    std::size_t crosses = 0;
    for (const Stroke& s : t.strokes.strokes) {
        double length = 0.0;
        for (std::uint32_t i = 1; i < s.count; ++i) {
            length +=
                (t.strokes.positions[s.first + i] - t.strokes.positions[s.first + i - 1]).length();
        }
        if (s.kind != LineKind::Cross) continue;
        ++crosses;
        EXPECT_LE(length, 0.6 * 12.0 + 1e-6);
        // The seed (texcoord 0) faces away from the light by more than 100 degrees.
        for (std::uint32_t i = 0; i < s.count; ++i) {
            if (t.strokes.texcoords[s.first + i] != 0.f) continue;
            EXPECT_LT(Vec3d(t.strokes.normals[s.first + i]).dot(light),
                      std::cos(100.0 * M_PI / 180.0) + 1e-3);
        }
    }
    EXPECT_GT(crosses, 100u);
    EXPECT_EQ(crosses, t.strokes.crossCount());
}

TEST(TestTracer, DensityAndMaxSeedsControlTheCount) {
    const Traced all = traceLevelSet("torus", [](HatchOptions& o) { o.trace.crossHatch = false; });
    const Traced few = traceLevelSet("torus", [](HatchOptions& o) {
        o.trace.crossHatch = false;
        o.trace.maxSeeds = 500;
    });
    const Traced sparse = traceLevelSet("torus", [](HatchOptions& o) {
        o.trace.crossHatch = false;
        o.seeds.density = 0.05;
    });
    EXPECT_LE(few.strokes.strokes.size(), 500u);
    EXPECT_GT(few.strokes.strokes.size(), 400u);
    EXPECT_LT(sparse.strokes.strokes.size(), all.strokes.strokes.size() / 2);
    EXPECT_EQ(few.stats.seeds, 500u);
}

TEST(TestTracer, EightBitTorusStaysOnItsSurface) {
    // Quantized data with the default (Gaussian) kernel: noisier directions, same guarantees.
    const Shape torus = Shape::parse("torus");
    const Volume v{makeDensity8(torus), "torus8", Polarity::Density};
    HatchOptions o = defaultOptions(v);
    const StrokeSet set = hatchVolume(v, 127.5, o);
    ASSERT_GT(set.strokes.size(), 500u);
    double distance = 0.0, angle = 0.0;
    std::size_t n = 0, segments = 0;
    for (const Stroke& s : set.strokes) {
        for (std::uint32_t i = 0; i < s.count; ++i) {
            const Vec3d p = set.positions[s.first + i];
            distance += torusDistance(torus, p);
            ++n;
            if (i == 0 || s.kind != LineKind::Hatch) continue;
            const Vec3d a = set.positions[s.first + i - 1];
            angle += degrees(
                std::asin(std::min(1.0, std::abs((p - a).unit().dot(azimuthal(0.5 * (a + p)))))));
            ++segments;
        }
    }
    EXPECT_LT(distance / static_cast<double>(n), 0.25);
    EXPECT_LT(angle / static_cast<double>(segments), 3.0);
}
