// Tone hatching (issue 13): the coherent field, tone-driven layers and even spacing, on
// shapes whose answers are known.
#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <vdbhatch/geometry/KernelChoice.h>
#include <vdbhatch/geometry/Shapes.h>
#include <vdbhatch/hierarchy/StatisticsHierarchy.h>
#include <vdbhatch/trace/Hatching.h>
#include <vdbhatch/trace/StrokeFile.h>

#include <cmath>
#include <functional>

#include "TestUtil.h"

using namespace vdbhatch;
using openvdb::Vec3d;

namespace {

Volume levelSet(const std::string& name) {
    const Shape s = Shape::parse(name);
    return Volume{makeLevelSet(s), name, Polarity::LevelSet};
}

Volume density8(const std::string& name) {
    return Volume{makeDensity8(Shape::parse(name)), name + "8", Polarity::Density};
}

double isoOf(const Volume& v) { return v.polarity == Polarity::LevelSet ? 0.0 : 127.5; }

HatchOptions toneOptions(const Volume& v) {
    HatchOptions o;
    o.kernel = defaultKernel(v);
    o.trace = TraceOptions::forVolume(v);
    return o;
}

StrokeSet hatch(const Volume& v, const std::function<void(HatchOptions&)>& tweak = {}) {
    HatchOptions o = toneOptions(v);
    if (tweak) tweak(o);
    return hatchVolume(v, isoOf(v), o);
}

Vec3d unitLight(const Vec3d& l) { return l / l.length(); }

double degrees(double radians) { return radians * 180.0 / M_PI; }

/// A segment of a stroke: midpoint, unit direction, the stroke it belongs to.
struct Segment {
    Vec3d mid, dir;
    std::size_t stroke;
};

std::vector<Segment> segments(const StrokeSet& set, LineKind kind) {
    std::vector<Segment> out;
    for (std::size_t s = 0; s < set.strokes.size(); ++s) {
        const Stroke& st = set.strokes[s];
        if (st.kind != kind) continue;
        for (std::uint32_t i = 1; i < st.count; ++i) {
            const Vec3d a = set.positions[st.first + i - 1], b = set.positions[st.first + i];
            if ((b - a).length() <= 0.0) continue;
            out.push_back({0.5 * (a + b), (b - a).unit(), s});
        }
    }
    return out;
}

/// Mean angle (degrees, lines without sign) between segments of different strokes whose
/// midpoints lie within @a radius of each other.
double neighbourAngle(const std::vector<Segment>& segs, double radius) {
    double sum = 0.0;
    std::size_t n = 0;
    for (std::size_t i = 0; i < segs.size(); ++i) {
        for (std::size_t j = i + 1; j < segs.size(); ++j) {
            if (segs[i].stroke == segs[j].stroke) continue;
            if ((segs[i].mid - segs[j].mid).length() > radius) continue;
            sum += degrees(std::acos(std::min(1.0, std::abs(segs[i].dir.dot(segs[j].dir)))));
            ++n;
        }
    }
    return n ? sum / double(n) : 0.0;
}

}  // namespace

TEST(TestToneHatching, ASphereIsHatchedOnItsDarkSideAndNotInItsLitCap) {
    for (const Volume& v : {levelSet("sphere"), density8("sphere")}) {
        const StrokeSet set = hatch(v);
        const Vec3d light = unitLight(kDefaultLight);
        std::size_t dark = 0, lit = 0;
        for (std::size_t i = 0; i < set.positions.size(); ++i) {
            const double nl = (set.positions[i] - Vec3d(0.0)).unit().dot(light);
            dark += nl < 0.0;
            lit += nl > 0.9;  // tone under 0.1: no layer draws there
        }
        EXPECT_GT(dark, 500u) << v.name;
        EXPECT_EQ(lit, 0u) << v.name;
        // Strokes ring the light's axis: neighbours run nearly parallel.
        EXPECT_LT(neighbourAngle(segments(set, LineKind::Hatch), 2.0), 12.0) << v.name;
        EXPECT_GT(set.crossCount(), 20u) << v.name;
    }
}

TEST(TestToneHatching, ASphereInATightBoxIsHatchedRightUpToItsDarkPole) {
    // The 8-bit sphere's box ends a voxel or two past the surface. The background continues
    // the data there, so no edge keeps strokes away from the caps that touch the box.
    const Volume v = density8("sphere");
    const StrokeSet set = hatch(v);
    const openvdb::CoordBBox box = v.grid->evalActiveVoxelBoundingBox();
    const double radius = 0.5 * (box.max()[0] - box.min()[0]) - 1.0;
    const Vec3d pole = -radius * unitLight(kDefaultLight), touch(0.0, radius, 0.0);
    double toPole = 1e9, toTouch = 1e9;
    for (const Vec3d& p : set.positions) {
        toPole = std::min(toPole, (p - pole).length());
        toTouch = std::min(toTouch, (p - touch).length());
    }
    EXPECT_LT(toPole, 3.0);
    EXPECT_LT(toTouch, 3.0) << "the +y cap, where the sphere touches its box, in shadow";
}

TEST(TestToneHatching, APlaneLitFromTheSideGetsEvenlySpacedParallelStrokes) {
    // z = 0, normal +z, in the default narrow band: the band is the data's whole depth, and
    // the tracer's edge keeps off only the faces that cut the surface (x and y).
    const Volume v{makeLevelSet(Shape::parse("plane")), "plane", Polarity::LevelSet};
    const Vec3d light(1.0, 0.0, 0.6);
    double spacing = 0.0;
    const StrokeSet set = hatch(v, [&](HatchOptions& o) {
        o.trace.light = light;
        spacing = o.trace.tone.spacing;
    });
    const std::vector<Segment> hatches = segments(set, LineKind::Hatch);
    ASSERT_GT(hatches.size(), 100u);
    // Along the isophote n x l, that is along y.
    double off = 0.0;
    for (const Segment& s : hatches) off += degrees(std::asin(std::min(1.0, std::abs(s.dir[0]))));
    EXPECT_LT(off / double(hatches.size()), 2.0);
    // Tone 1 - n.l = 0.49: one layer at density 0.97, lines about spacing / 0.97 apart.
    // Strokes keep half that from each other and leave no gap much wider than it.
    double nearest = 0.0;
    std::size_t counted = 0;
    for (std::size_t i = 0; i < hatches.size(); i += 7) {
        const Vec3d& p = hatches[i].mid;
        if (std::abs(p[0]) > 10.0 || std::abs(p[1]) > 10.0) continue;  // the middle
        double best = 1e9;
        for (const Segment& q : hatches) {
            if (q.stroke != hatches[i].stroke) best = std::min(best, std::abs(q.mid[0] - p[0]));
        }
        nearest += best;
        ++counted;
    }
    ASSERT_GT(counted, 5u);
    EXPECT_LT(nearest / double(counted), 1.6 * spacing);
    EXPECT_EQ(set.crossCount(), 0u);  // the darker half starts at tone 0.5
}

TEST(TestToneHatching, TorusHatchesFollowE1) {
    const StrokeSet set = hatch(levelSet("torus"));
    const std::vector<Segment> hatches = segments(set, LineKind::Hatch);
    ASSERT_GT(hatches.size(), 1000u);
    // e1 runs along the meridians: no component along the parallel.
    double angle = 0.0;
    for (const Segment& s : hatches) {
        const Vec3d around = Vec3d(-s.mid[1], s.mid[0], 0.0).unit();
        angle += degrees(std::asin(std::min(1.0, std::abs(s.dir.dot(around)))));
    }
    EXPECT_LT(angle / double(hatches.size()), 0.5);
}

TEST(TestToneHatching, NoTwoStrokesOfALayerComeCloserThanHalfTheSpacing) {
    for (const Volume& v : {levelSet("torus"), density8("ellipsoid")}) {
        double spacing = 0.0;
        const StrokeSet set = hatch(v, [&](HatchOptions& o) { spacing = o.trace.tone.spacing; });
        ASSERT_GT(set.strokes.size(), 200u);
        // Every point of a stroke was checked against the samples of the strokes before it.
        std::size_t checked = 0, close = 0;
        for (std::size_t s = 0; s < set.strokes.size(); s += 5) {
            const Stroke& a = set.strokes[s];
            for (std::uint32_t i = 0; i < a.count; ++i) {
                const Vec3d p = set.positions[a.first + i];
                const Vec3d n(set.normals[a.first + i]);
                for (std::size_t t = 0; t < set.strokes.size(); ++t) {
                    const Stroke& b = set.strokes[t];
                    if (t == s || b.kind != a.kind) continue;
                    for (std::uint32_t j = 0; j < b.count; ++j) {
                        const Vec3d q = set.positions[b.first + j];
                        if (Vec3d(set.normals[b.first + j]).dot(n) <= 0.0) continue;
                        close += (q - p).length() < 0.5 * spacing * (1.0 - 1e-3);
                    }
                }
                ++checked;
            }
        }
        EXPECT_GT(checked, 300u) << v.name;
        EXPECT_EQ(close, 0u) << v.name;
    }
}

TEST(TestToneHatching, TheSameStrokesForAnyThreadCount) {
    const Volume v = density8("torus");
    StrokeSet one, all;
    {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
        one = hatch(v);
    }
    all = hatch(v);
    ASSERT_GT(one.strokes.size(), 100u);
    ASSERT_EQ(one.positions.size(), all.positions.size());
    ASSERT_EQ(one.strokes.size(), all.strokes.size());
    for (std::size_t i = 0; i < one.positions.size(); ++i) {
        ASSERT_EQ(one.positions[i], all.positions[i]) << i;
    }
}

TEST(TestToneHatching, MovingTheLightKeepsTheCandidatesAndChangesTheChoice) {
    const Volume v = density8("torus");
    const HatchOptions base = toneOptions(v);
    const StatisticsHierarchy h = StatisticsHierarchy::build(v, statisticsKernel(v));
    const std::vector<Seed> candidates =
        placeSeeds(v, h, 127.5, KernelSpec{KernelType::BSpline, 1.0},
                   candidateOptions(base.seeds, base.trace, v));
    ASSERT_GT(candidates.size(), 500u);
    std::vector<std::vector<Vec3d>> seedsUsed;
    for (const Vec3d& light : {Vec3d(-0.3, -0.8, 0.5), Vec3d(0.8, 0.2, 0.3)}) {
        HatchOptions o = base;
        o.trace.light = light;
        const StrokeSet set = hatchVolume(v, h, 127.5, o);
        std::vector<Vec3d> used;
        for (const Stroke& s : set.strokes) {
            for (std::uint32_t i = 0; i < s.count; ++i) {
                if (set.texcoords[s.first + i] == 0.f) used.push_back(set.positions[s.first + i]);
            }
        }
        ASSERT_GT(used.size(), 100u);
        // Each stroke starts at a candidate, moved onto the surface's front offset only.
        for (std::size_t k = 0; k < used.size(); k += 3) {
            double best = 1e9;
            for (const Seed& c : candidates) best = std::min(best, (c.position - used[k]).length());
            ASSERT_LT(best, 0.1) << k;
        }
        seedsUsed.push_back(used);
    }
    EXPECT_NE(seedsUsed[0].size(), seedsUsed[1].size());
}

TEST(TestToneHatching, ADarkerToneGivesMoreInk) {
    // A sphere's area is uniform in n.l (Archimedes), so ink per band of n.l compares directly.
    const Volume v = levelSet("sphere");
    const StrokeSet set = hatch(v);
    const Vec3d light = unitLight(kDefaultLight);
    double ink[4] = {0, 0, 0, 0};
    for (const Stroke& s : set.strokes) {
        for (std::uint32_t i = 1; i < s.count; ++i) {
            const Vec3d a = set.positions[s.first + i - 1], b = set.positions[s.first + i];
            const double tone = 1.0 - std::max(0.0, (0.5 * (a + b)).unit().dot(light));
            const int band = std::min(3, int(tone * 4.0));
            ink[band] += (b - a).length();
        }
    }
    for (int b = 1; b < 4; ++b) EXPECT_GT(ink[b], 0.9 * ink[b - 1]) << b;
    EXPECT_GT(ink[3], 2.0 * ink[1]);
    // And the gamma that darkens the mid tones gives more ink overall: the lit half's mean
    // tone goes from 1/3 to 2/3 while the dark half stays at 1, 25% more ink in all.
    auto total = [](const StrokeSet& s) {
        double l = 0.0;
        for (const Stroke& st : s.strokes)
            for (std::uint32_t i = 1; i < st.count; ++i)
                l += (s.positions[st.first + i] - s.positions[st.first + i - 1]).length();
        return l;
    };
    const double darker = total(hatch(v, [](HatchOptions& o) { o.trace.tone.gamma = 0.5; }));
    const double lighter = total(hatch(v, [](HatchOptions& o) { o.trace.tone.gamma = 2.0; }));
    EXPECT_GT(darker, 1.12 * lighter);
}

TEST(TestToneHatching, AFieldCacheKeptAcrossIsoValuesGivesTheSameStrokes) {
    // The viewer keeps one cache from trace to trace: the second trace, at another iso-value,
    // must not see the first one's coherent field.
    const Volume v = density8("torus");
    const StatisticsHierarchy h = StatisticsHierarchy::build(v, statisticsKernel(v));
    for (const HatchingMode mode : {HatchingMode::Tone, HatchingMode::Curvature}) {
        HatchOptions o = toneOptions(v);
        o.trace = TraceOptions::forVolume(v, mode);
        FieldCache cache(v, o.kernel, CurvatureOptions::forGrid(*v.grid));
        cache.setReusable(true);
        for (const double iso : {100.0, 150.0, 100.0}) {
            const StrokeSet fresh = hatchVolume(v, h, iso, o);
            const StrokeSet kept = hatchVolume(v, h, iso, o, nullptr, {}, &cache);
            ASSERT_GT(fresh.strokes.size(), 10u) << hatchingModeName(mode) << " at " << iso;
            ASSERT_EQ(kept.positions.size(), fresh.positions.size()) << hatchingModeName(mode);
            EXPECT_TRUE(kept.positions == fresh.positions) << hatchingModeName(mode) << " " << iso;
            EXPECT_TRUE(kept.normals == fresh.normals) << hatchingModeName(mode) << " " << iso;
        }
        EXPECT_GT(cache.blockCount(), 0u);
    }
}

TEST(TestToneHatching, ABoundedCacheGivesTheSameStrokes) {
    // Issue 15: with the smallest cache the memory limit allows, blocks of the coherent field
    // are evicted and computed again, rewritten as they come back; the strokes are the same
    // bit for bit, at each iso-value of a cache kept across traces too.
    const Volume v = density8("torus");
    const StatisticsHierarchy h = StatisticsHierarchy::build(v, statisticsKernel(v));
    HatchOptions o = toneOptions(v);
    FieldCache cache(v, o.kernel, CurvatureOptions::forGrid(*v.grid), FieldCache::kMinimumBytes);
    cache.setReusable(true);
    for (const double iso : {100.0, 150.0}) {
        HatchReport fresh, bounded;
        const StrokeSet a = hatchVolume(v, h, iso, o, &fresh);
        const StrokeSet b = hatchVolume(v, h, iso, o, &bounded, {}, &cache);
        ASSERT_GT(a.strokes.size(), 10u) << iso;
        EXPECT_EQ(fresh.traceStats.cacheEvictions, 0u);
        EXPECT_GT(bounded.traceStats.cacheEvictions, 0u) << iso;
        EXPECT_TRUE(a.positions == b.positions) << iso;
        EXPECT_TRUE(a.normals == b.normals) << iso;
        EXPECT_TRUE(a.texcoords == b.texcoords) << iso;
        EXPECT_EQ(encodeStrokeFile(a), encodeStrokeFile(b)) << iso;
    }
}

// Issue 15: a volume given up to hatching lets go of the leaves tracing cannot read once the
// seeds are placed, and the stroke file is the same bytes: tone and curvature hatching, the
// exact field, kernels whose reach passes the next leaf, ridges and valleys, a ball the box
// cuts (its face crossed by the surface) and a cropped one. A noisy ball in a box of noise,
// dense as a scan is: its far leaves go, and the active voxels' box stays.
TEST(TestToneHatching, AVolumeGivenUpIsTrimmedAndHatchesTheSameBytes) {
    struct Case {
        const char* what;
        openvdb::Vec3d centre;
        const char* kernel;  // empty: the default
        std::function<void(HatchOptions&)> tweak;
    };
    const openvdb::Vec3d middle(64.0), cut(64.0, 64.0, 4.0);
    const std::vector<Case> cases = {
        {"tone", middle, "", {}},
        {"tone, cut by the box", cut, "", {}},
        {"tone, gauss:3", middle, "gauss:3", {}},
        {"tone, bspline-qi, cropped", middle, "bspline-qi", {}},
        {"curvature, catmull-rom", middle, "catmull-rom",
         [](HatchOptions& o) { o.trace.hatching = HatchingMode::Curvature; }},
        {"curvature, exact field", middle, "catmull-rom",
         [](HatchOptions& o) {
             o.trace.hatching = HatchingMode::Curvature;
             o.trace.field = FieldMode::Exact;
         }},
        {"tone, ridges and valleys", middle, "",
         [](HatchOptions& o) { o.lines.ridges = o.lines.valleys = true; }},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.what);
        Volume volume{test::noisyBallScan(128, c.centre), "ball", Polarity::Density};
        if (std::string(c.what).find("cropped") != std::string::npos) {
            volume.crop = openvdb::BBoxd(openvdb::Vec3d(46.0), openvdb::Vec3d(76.0));
        }
        HatchOptions o = toneOptions(volume);
        if (*c.kernel) o.kernel = KernelSpec::parse(c.kernel);
        if (c.tweak) c.tweak(o);
        HatchReport whole, trimmed;
        const StrokeSet a = hatchVolume(volume, 60.0, o, &whole);
        ASSERT_GT(a.strokes.size(), 10u);
        EXPECT_EQ(whole.trimmedLeaves, 0u);
        const openvdb::FloatGrid::Ptr grid = volume.grid;
        const std::size_t leaves = grid->tree().leafCount();
        const openvdb::CoordBBox box = grid->evalActiveVoxelBoundingBox();
        const StrokeSet b = hatchVolume(std::move(volume), 60.0, o, &trimmed);
        EXPECT_EQ(trimmed.leaves, leaves);
        EXPECT_GT(trimmed.trimmedLeaves, 0u);
        EXPECT_EQ(grid->tree().leafCount(), leaves - trimmed.trimmedLeaves);
        EXPECT_EQ(grid->evalActiveVoxelBoundingBox(), box);
        EXPECT_EQ(trimmed.lineStats.kept[0], whole.lineStats.kept[0]);
        EXPECT_EQ(encodeStrokeFile(b), encodeStrokeFile(a));
    }
}

// Where no seed is placed nothing is let go of, and the report says why there is none.
TEST(TestToneHatching, AVolumeGivenUpWithoutSeedsKeepsItsLeaves) {
    Volume volume{test::noisyBallScan(48, openvdb::Vec3d(24.0)), "ball", Polarity::Density};
    const std::size_t leaves = volume.grid->tree().leafCount();
    const openvdb::FloatGrid::Ptr grid = volume.grid;
    const HatchOptions o = toneOptions(volume);
    HatchReport r;
    const StrokeSet set = hatchVolume(std::move(volume), 500.0, o, &r);
    EXPECT_TRUE(set.strokes.empty());
    EXPECT_EQ(r.trimmedLeaves, 0u);
    EXPECT_EQ(grid->tree().leafCount(), leaves);
    EXPECT_TRUE(test::contains(r.noSeeds, "iso 500 is outside the values"));
}
