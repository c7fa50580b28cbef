// The stroke tracer (trace/StrokeTracer.h) called directly with hand-made seeds: a seed on a
// cylinder gives a hatch along its circle on the front side, bounded by maxLength and
// maxTurnDegrees, closing on itself when allowed to go round, and a cross-hatch along the
// axis that stops at the volume's edge; a seed on a sphere or off the surface gives nothing;
// strokes come out in seed order, thinned by maxSeeds, the same for 1 and 2 threads.
#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <vdbhatch/geometry/Shapes.h>
#include <vdbhatch/trace/StrokeTracer.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace vdbhatch {
namespace {

using openvdb::Vec3d;

const KernelSpec kKernel = KernelSpec::parse("bspline-qi");

Volume levelSet(const std::string& name) {
    ShapeGridOptions g;
    g.halfWidth = 5.0;  // holds bspline-qi's reach of 3 voxels
    return Volume{makeLevelSet(Shape::parse(name), g), name, Polarity::LevelSet};
}

const Volume& cylinder() {
    static const Volume v = levelSet("cylinder");  // radius 20, axis z, z in [-26, 26]
    return v;
}

/// A seed on the cylinder at azimuth @a a (radians) and height @a z, just outside.
Seed cylinderSeed(double a, double z, double radius = 20.02) {
    Seed s;
    s.position = Vec3d(radius * std::cos(a), radius * std::sin(a), z);
    s.normal = Vec3d(std::cos(a), std::sin(a), 0.0);
    s.cell = openvdb::Coord::floor(s.position);
    s.probability = 1.f;
    return s;
}

TraceOptions hatchOnly() {
    TraceOptions o = TraceOptions::forGrid(*cylinder().grid);
    o.crossHatch = false;
    return o;
}

double strokeLength(const StrokeSet& set, const Stroke& s) {
    double l = 0.0;
    for (std::uint32_t i = 1; i < s.count; ++i) {
        l += (set.positions[s.first + i] - set.positions[s.first + i - 1]).length();
    }
    if (s.closed) l += (set.positions[s.first] - set.positions[s.first + s.count - 1]).length();
    return l;
}

/// Every point of @a s just outside the cylinder, with the normal pointing out.
void expectOnTheFrontSide(const StrokeSet& set, const Stroke& s) {
    for (std::uint32_t i = 0; i < s.count; ++i) {
        const Vec3d p = set.positions[s.first + i];
        const double rho = std::hypot(p[0], p[1]);
        EXPECT_GT(rho - 20.0, 0.005) << "not outside at " << p;
        EXPECT_LT(rho - 20.0, 0.06) << "too far out at " << p;
        const Vec3d radial(p[0] / rho, p[1] / rho, 0.0);
        EXPECT_GT(Vec3d(set.normals[s.first + i]).dot(radial), 0.999) << p;
        if (i == 0) continue;
        // The chord between two points stays on the front side too (points 0.02 to 0.04
        // out, chords within 0.02 of the curved offset surface).
        const Vec3d m = 0.5 * (p + set.positions[s.first + i - 1]);
        EXPECT_GT(std::hypot(m[0], m[1]), 20.0 - 0.01) << "chord dips in at " << m;
    }
}

TEST(TestStrokeTracer, ASeedOnACylinderGivesAHatchAlongItsCircle) {
    const TraceOptions o = hatchOnly();
    TraceStats stats;
    const StrokeSet set =
        traceStrokes(cylinder(), {cylinderSeed(0.4, 2.0)}, 0.0, kKernel, o, &stats);
    ASSERT_EQ(set.strokes.size(), 1u);
    const Stroke& s = set.strokes[0];
    EXPECT_EQ(s.kind, LineKind::Hatch);
    EXPECT_FALSE(s.closed);
    EXPECT_EQ(s.first, 0u);
    ASSERT_EQ(s.count, set.positions.size());
    ASSERT_GT(s.count, 5u);
    EXPECT_EQ(set.normals.size(), set.positions.size());
    EXPECT_EQ(set.texcoords.size(), set.positions.size());
    expectOnTheFrontSide(set, s);
    // Along the circle: constant height, points in order of azimuth around the seed's 0.4.
    const auto azimuth = [&](std::uint32_t i) {
        return std::atan2(set.positions[i][1], set.positions[i][0]);
    };
    const double turn = azimuth(1) > azimuth(0) ? 1.0 : -1.0;  // either way round
    for (std::uint32_t i = 0; i < s.count; ++i) {
        const Vec3d p = set.positions[i];
        EXPECT_NEAR(p[2], 2.0, 0.01) << p;
        if (i > 0) {
            EXPECT_GT(turn * (azimuth(i) - azimuth(i - 1)), 0.0) << "turns back at " << p;
        }
    }
    // The seed's azimuth lies between the ends.
    EXPECT_LT((azimuth(0) - 0.4) * (azimuth(s.count - 1) - 0.4), 0.0);
    // Both sides stop at half the maximum length, 12 voxels in all.
    EXPECT_NEAR(strokeLength(set, s), o.maxLength, 2.0 * o.minStep);
    EXPECT_LE(strokeLength(set, s), o.maxLength + 1e-9);
    EXPECT_EQ(stats.stops[std::size_t(StopReason::Length)], 2u);
    EXPECT_EQ(stats.seeds, 1u);
    EXPECT_EQ(stats.seedsWithout, 0u);
    EXPECT_EQ(stats.tooShort, 0u);
    EXPECT_GT(stats.steps, 0u);
    EXPECT_GT(stats.fieldSamples, stats.steps);
    EXPECT_GT(stats.cacheBlocks, 0u);
    EXPECT_EQ(set.source.iso, 0.0);
    EXPECT_EQ(set.source.polarity, Polarity::LevelSet);
}

TEST(TestStrokeTracer, TexcoordsRunFromMinusAToBThroughTheSeed) {
    const StrokeSet set =
        traceStrokes(cylinder(), {cylinderSeed(2.0, -5.0)}, 0.0, kKernel, hatchOnly());
    ASSERT_EQ(set.strokes.size(), 1u);
    const Stroke& s = set.strokes[0];
    const float a = set.texcoords[s.first], b = set.texcoords[s.first + s.count - 1];
    EXPECT_LT(a, 0.f);
    EXPECT_GT(b, 0.f);
    EXPECT_NEAR(b - a, 1.0, 1e-5);
    int seeds = 0;
    for (std::uint32_t i = 0; i < s.count; ++i) {
        if (set.texcoords[s.first + i] == 0.f) {
            ++seeds;
            // The seed point is the seed projected onto the offset surface.
            EXPECT_LT((set.positions[s.first + i] - cylinderSeed(2.0, -5.0).position).length(),
                      0.05);
        }
        if (i > 0) {
            EXPECT_GT(set.texcoords[s.first + i], set.texcoords[s.first + i - 1]);
        }
    }
    EXPECT_EQ(seeds, 1);
}

TEST(TestStrokeTracer, MaxLengthBoundsTheStroke) {
    for (double maxLength : {3.0, 6.0, 12.0, 20.0}) {
        TraceOptions o = hatchOnly();
        o.maxLength = maxLength;
        o.minLength = 1.0;
        TraceStats stats;
        const StrokeSet set =
            traceStrokes(cylinder(), {cylinderSeed(-1.0, 0.5)}, 0.0, kKernel, o, &stats);
        ASSERT_EQ(set.strokes.size(), 1u) << maxLength;
        const double l = strokeLength(set, set.strokes[0]);
        EXPECT_LE(l, maxLength + 1e-9);
        EXPECT_GT(l, maxLength - 2.0 * o.minStep) << maxLength;
        EXPECT_EQ(stats.stops[std::size_t(StopReason::Length)], 2u) << maxLength;
        expectOnTheFrontSide(set, set.strokes[0]);
    }
}

TEST(TestStrokeTracer, StrokesStopWhereTheDirectionTurnedTooFar) {
    TraceOptions o = hatchOnly();
    o.maxLength = 100.0;
    o.maxTurnDegrees = 45.0;
    TraceStats stats;
    const StrokeSet set =
        traceStrokes(cylinder(), {cylinderSeed(1.0, 0.0)}, 0.0, kKernel, o, &stats);
    ASSERT_EQ(set.strokes.size(), 1u);
    EXPECT_EQ(stats.stops[std::size_t(StopReason::Turn)], 2u);
    // 45 degrees either way round a circle of radius 20: an arc of 2 * 20 * pi / 4.
    const double l = strokeLength(set, set.strokes[0]);
    EXPECT_LE(l, 2.0 * 20.05 * M_PI / 4.0);
    EXPECT_GT(l, 2.0 * 20.0 * M_PI / 4.0 - 2.0 * o.maxStep);
    for (std::uint32_t i = 0; i < set.strokes[0].count; ++i) {
        const Vec3d p = set.positions[i];
        EXPECT_LE(std::abs(std::atan2(p[1], p[0]) - 1.0), M_PI / 4.0 + 1e-3) << p;
    }
}

TEST(TestStrokeTracer, AStrokeAllowedToGoRoundClosesOnItself) {
    TraceOptions o = hatchOnly();
    o.maxLength = 400.0;
    o.maxTurnDegrees = 180.0;
    TraceStats stats;
    const StrokeSet set =
        traceStrokes(cylinder(), {cylinderSeed(0.0, -3.0)}, 0.0, kKernel, o, &stats);
    ASSERT_EQ(set.strokes.size(), 1u);
    const Stroke& s = set.strokes[0];
    EXPECT_TRUE(s.closed);
    EXPECT_EQ(stats.stops[std::size_t(StopReason::Closed)], 1u);
    // Once round (the last point within a step of the seed), and no more.
    EXPECT_NEAR(strokeLength(set, s), 2.0 * M_PI * 20.03, o.maxStep);
    std::vector<double> azimuths;
    for (std::uint32_t i = 0; i < s.count; ++i) {
        azimuths.push_back(
            std::atan2(set.positions[s.first + i][1], set.positions[s.first + i][0]));
    }
    std::sort(azimuths.begin(), azimuths.end());
    double gap = azimuths.front() + 2.0 * M_PI - azimuths.back();
    for (std::size_t i = 1; i < azimuths.size(); ++i)
        gap = std::max(gap, azimuths[i] - azimuths[i - 1]);
    EXPECT_LT(gap * 20.0, o.maxStep) << "the circle is not covered";
    expectOnTheFrontSide(set, s);
    // A closed stroke is one side: it starts at the seed.
    EXPECT_EQ(set.texcoords[s.first], 0.f);
}

TEST(TestStrokeTracer, ACrossHatchRunsAlongTheAxisToTheVolumesEdge) {
    TraceOptions o = TraceOptions::forGrid(*cylinder().grid);
    o.maxLength = 100.0;        // crosses: 60, longer than the 52 voxel high volume
    o.crossAngleDegrees = 0.0;  // cross-hatch everywhere
    TraceStats stats;
    const StrokeSet set =
        traceStrokes(cylinder(), {cylinderSeed(0.7, 1.0)}, 0.0, kKernel, o, &stats);
    ASSERT_EQ(set.strokes.size(), 2u);
    EXPECT_EQ(set.strokes[0].kind, LineKind::Hatch);
    EXPECT_EQ(set.strokes[1].kind, LineKind::Cross);
    EXPECT_EQ(set.crossCount(), 1u);
    const Stroke& c = set.strokes[1];
    expectOnTheFrontSide(set, c);
    double lo = 1e9, hi = -1e9;
    for (std::uint32_t i = 0; i < c.count; ++i) {
        const Vec3d p = set.positions[c.first + i];
        EXPECT_NEAR(std::atan2(p[1], p[0]), 0.7, 1e-3) << "off the generator at " << p;
        lo = std::min(lo, p[2]);
        hi = std::max(hi, p[2]);
    }
    // The active voxels end at z = +-26; bspline-qi's reach at voxels (2) and one voxel
    // more keep strokes within 23 of the middle, and they go on to within a step of it.
    EXPECT_LE(hi, 23.0 + 1e-9);
    EXPECT_GE(lo, -23.0 - 1e-9);
    EXPECT_GT(hi, 23.0 - o.maxStep);
    EXPECT_LT(lo, -23.0 + o.maxStep);
    EXPECT_EQ(stats.stops[std::size_t(StopReason::Edge)], 2u);
}

TEST(TestStrokeTracer, CrossHatchesOnlyWhereTheSurfaceFacesAwayFromTheLight) {
    TraceOptions o = TraceOptions::forGrid(*cylinder().grid);
    o.light = Vec3d(1, 0, 0);
    o.crossAngleDegrees = 70.0;
    // Facing the light (normal +x), at 90 degrees to it, and facing away.
    const std::vector<Seed> seeds = {cylinderSeed(0.0, 0.0), cylinderSeed(M_PI / 2, 0.0),
                                     cylinderSeed(M_PI, 0.0)};
    const StrokeSet set = traceStrokes(cylinder(), seeds, 0.0, kKernel, o);
    ASSERT_EQ(set.strokes.size(), 5u);
    const LineKind expected[] = {LineKind::Hatch, LineKind::Hatch, LineKind::Cross, LineKind::Hatch,
                                 LineKind::Cross};
    for (std::size_t i = 0; i < 5; ++i) EXPECT_EQ(set.strokes[i].kind, expected[i]) << i;
    // Each cross-hatch lies on the generator through its hatch's seed.
    for (std::size_t i : {std::size_t(2), std::size_t(4)}) {
        const Vec3d p = set.positions[set.strokes[i].first];
        const double a = std::atan2(p[1], p[0]);
        EXPECT_NEAR(std::abs(a), i == 2 ? M_PI / 2 : M_PI, 1e-3);
    }
}

TEST(TestStrokeTracer, ASeedOnASphereGivesNoStroke) {
    const Volume sphere = levelSet("sphere");
    TraceStats stats;
    Seed s;
    s.position = Vec3d(0.0, -20.02, 0.0);
    s.normal = Vec3d(0, -1, 0);
    s.cell = openvdb::Coord(0, -21, 0);
    const StrokeSet set =
        traceStrokes(sphere, {s}, 0.0, kKernel, TraceOptions::forGrid(*sphere.grid), &stats);
    EXPECT_TRUE(set.strokes.empty());
    EXPECT_TRUE(set.positions.empty());
    EXPECT_EQ(stats.seeds, 1u);
    EXPECT_EQ(stats.seedsWithout, 1u);
}

TEST(TestStrokeTracer, SeedsOffTheSurfaceOrAtTheEdgeGiveNoStroke) {
    TraceStats stats;
    const std::vector<Seed> seeds = {
        cylinderSeed(0.0, 0.0, 0.0),   // on the axis, deep inside
        cylinderSeed(0.0, 0.0, 40.0),  // far outside the band
        cylinderSeed(1.0, 25.0),       // on the surface, but within the kernel's reach of the edge
    };
    const StrokeSet set = traceStrokes(cylinder(), seeds, 0.0, kKernel,
                                       TraceOptions::forGrid(*cylinder().grid), &stats);
    EXPECT_TRUE(set.strokes.empty());
    EXPECT_EQ(stats.seeds, 3u);
    EXPECT_EQ(stats.seedsWithout, 3u);
}

TEST(TestStrokeTracer, StrokesShorterThanMinLengthAreDropped) {
    TraceOptions o = hatchOnly();
    o.minLength = o.maxLength + 1.0;
    TraceStats stats;
    const StrokeSet set =
        traceStrokes(cylinder(), {cylinderSeed(0.0, 0.0)}, 0.0, kKernel, o, &stats);
    EXPECT_TRUE(set.strokes.empty());
    EXPECT_TRUE(set.positions.empty());
    EXPECT_EQ(stats.tooShort, 1u);
    EXPECT_EQ(stats.seedsWithout, 0u);
}

std::vector<Seed> manySeeds(std::size_t n) {
    std::vector<Seed> seeds;
    for (std::size_t i = 0; i < n; ++i) {
        seeds.push_back(cylinderSeed(0.37 * double(i), -18.0 + 36.0 * double(i) / double(n)));
    }
    return seeds;
}

TEST(TestStrokeTracer, StrokesComeOutInSeedOrder) {
    const std::vector<Seed> seeds = manySeeds(300);  // more than one chunk of 256
    const StrokeSet set = traceStrokes(cylinder(), seeds, 0.0, kKernel, hatchOnly());
    ASSERT_EQ(set.strokes.size(), seeds.size());
    for (std::size_t i = 0; i < seeds.size(); ++i) {
        const Stroke& s = set.strokes[i];
        if (i > 0) {
            EXPECT_EQ(s.first, set.strokes[i - 1].first + set.strokes[i - 1].count);
        }
        bool found = false;
        for (std::uint32_t j = 0; j < s.count && !found; ++j) {
            found = set.texcoords[s.first + j] == 0.f &&
                    (set.positions[s.first + j] - seeds[i].position).length() < 0.05;
        }
        EXPECT_TRUE(found) << "stroke " << i << " does not pass its seed";
    }
}

TEST(TestStrokeTracer, MaxSeedsThinsTheSeedsToAStableSubset) {
    const std::vector<Seed> seeds = manySeeds(120);
    TraceOptions o = hatchOnly();
    o.maxSeeds = 40;
    TraceStats stats;
    const StrokeSet set = traceStrokes(cylinder(), seeds, 0.0, kKernel, o, &stats);
    EXPECT_EQ(stats.seeds, 40u);
    const std::vector<Seed> kept = thinSeeds(seeds, 40);
    ASSERT_EQ(kept.size(), 40u);
    o.maxSeeds = 0;
    const StrokeSet direct = traceStrokes(cylinder(), kept, 0.0, kKernel, o);
    ASSERT_EQ(set.strokes.size(), direct.strokes.size());
    EXPECT_EQ(set.positions, direct.positions);
    // Fewer seeds than the limit are all kept.
    EXPECT_EQ(thinSeeds(seeds, 500).size(), seeds.size());
    EXPECT_EQ(thinSeeds(seeds, 0).size(), seeds.size());
}

TEST(TestStrokeTracer, CachedAndExactFieldsGiveTheSameCircle) {
    for (FieldMode mode : {FieldMode::Cached, FieldMode::Exact}) {
        TraceOptions o = hatchOnly();
        o.field = mode;
        TraceStats stats;
        const StrokeSet set =
            traceStrokes(cylinder(), {cylinderSeed(2.5, 4.0)}, 0.0, kKernel, o, &stats);
        ASSERT_EQ(set.strokes.size(), 1u);
        expectOnTheFrontSide(set, set.strokes[0]);
        for (const Vec3d& p : set.positions) EXPECT_NEAR(p[2], 4.0, 0.01);
        EXPECT_NEAR(strokeLength(set, set.strokes[0]), o.maxLength, 2.0 * o.minStep);
        EXPECT_EQ(stats.cacheBlocks > 0, mode == FieldMode::Cached);
    }
}

TEST(TestStrokeTracer, TheOutputIsTheSameForOneAndTwoThreads) {
    const std::vector<Seed> seeds = manySeeds(600);
    TraceOptions o = TraceOptions::forGrid(*cylinder().grid);
    StrokeSet one, two;
    TraceStats s1, s2;
    std::vector<double> fractions;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = traceStrokes(cylinder(), seeds, 0.0, kKernel, o, &s1,
                           [&](double f) { fractions.push_back(f); });
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        two = traceStrokes(cylinder(), seeds, 0.0, kKernel, o, &s2);
    }
    ASSERT_GT(one.strokes.size(), seeds.size());  // hatches and some cross-hatches
    EXPECT_GT(one.crossCount(), 0u);
    EXPECT_EQ(one.positions, two.positions);
    EXPECT_EQ(one.normals, two.normals);
    EXPECT_EQ(one.texcoords, two.texcoords);
    ASSERT_EQ(one.strokes.size(), two.strokes.size());
    for (std::size_t i = 0; i < one.strokes.size(); ++i) {
        EXPECT_EQ(one.strokes[i].first, two.strokes[i].first);
        EXPECT_EQ(one.strokes[i].count, two.strokes[i].count);
        EXPECT_EQ(one.strokes[i].kind, two.strokes[i].kind);
        EXPECT_EQ(one.strokes[i].closed, two.strokes[i].closed);
    }
    EXPECT_EQ(s1.steps, s2.steps);
    EXPECT_EQ(s1.stops, s2.stops);
    EXPECT_EQ(s1.cacheBlocks, s2.cacheBlocks);
    // One thread reports progress after every chunk, ending with all seeds done.
    ASSERT_FALSE(fractions.empty());
    for (std::size_t i = 1; i < fractions.size(); ++i) EXPECT_GT(fractions[i], fractions[i - 1]);
    EXPECT_DOUBLE_EQ(fractions.back(), 1.0);
}

}  // namespace
}  // namespace vdbhatch
