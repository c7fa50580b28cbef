// Tracing benchmark: accuracy of strokes on the analytic float torus against its exact
// curvature lines, the tolerance's effect on points per stroke, deviation and time, the
// cached field against the exact one, closed loops around the tube, and tracing speed on a
// torus with 50K+ seeds and on engine.nrrd (seeding excluded). Prints JSON for
// bench/run_tracing.py.
//
// usage: bench_tracing [--engine PATH] [--repeat N]
#include <tbb/global_control.h>
#include <vdbhatch/geometry/KernelChoice.h>
#include <vdbhatch/geometry/Shapes.h>
#include <vdbhatch/io/VolumeFile.h>
#include <vdbhatch/trace/Hatching.h>
#include <vdbhatch/trace/StrokeFile.h>
#include <vdbhatch/util/Json.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "BenchArgs.h"

using namespace vdbhatch;
using openvdb::Vec3d;

namespace {

struct Scene {
    Shape shape;
    Volume volume;
    StatisticsHierarchy hierarchy;
    KernelSpec kernel;
};

Scene torusScene(double major, double minor) {
    Scene s;
    s.shape = Shape::parse("torus");
    s.shape.major = major;
    s.shape.minor = minor;
    ShapeGridOptions g;
    g.halfWidth = 5.0;
    s.volume = Volume{makeLevelSet(s.shape, g), "torus", Polarity::LevelSet};
    s.hierarchy = StatisticsHierarchy::build(s.volume, statisticsKernel(s.volume));
    s.kernel = defaultKernel(s.volume);
    return s;
}

Vec3d azimuthal(const Vec3d& p) { return Vec3d(-p[1], p[0], 0.0).unit(); }
double deg(double r) { return r * 180.0 / M_PI; }

struct Accuracy {
    double distance = 0, outside = 0, hatchAngle = 0, crossAngle = 0, planeDeviation = 0,
           worstDip = 0;
    std::size_t points = 0, strokes = 0, crosses = 0;
    double segmentsPerStroke = 0;
};

/// Against the exact torus: distance of points to the surface, share on the front side,
/// chord angle to the meridian (hatches) or parallel (cross-hatches), distance of hatch
/// points from their seed's meridian plane (the analytic line), deepest chord midpoint.
Accuracy measure(const Shape& t, const StrokeSet& set) {
    Accuracy a;
    std::size_t hatchSeg = 0, crossSeg = 0, hatchPts = 0;
    for (const Stroke& s : set.strokes) {
        ++a.strokes;
        if (s.kind == LineKind::Cross) ++a.crosses;
        Vec3d seed = set.positions[s.first];
        for (std::uint32_t i = 0; i < s.count; ++i) {
            if (set.texcoords[s.first + i] == 0.f) seed = set.positions[s.first + i];
        }
        const Vec3d plane = azimuthal(seed);
        for (std::uint32_t i = 0; i < s.count; ++i) {
            const Vec3d p = set.positions[s.first + i];
            const double rho = std::hypot(p[0], p[1]);
            a.distance += std::abs(std::hypot(rho - t.major, p[2]) - t.minor);
            a.outside += t.at(p).value > 0.0 ? 1.0 : 0.0;
            ++a.points;
            if (s.kind == LineKind::Hatch) {
                a.planeDeviation += std::abs((p - seed).dot(plane));
                ++hatchPts;
            }
            if (i == 0) continue;
            const Vec3d q = set.positions[s.first + i - 1];
            const Vec3d m = 0.5 * (p + q);
            a.worstDip = std::min(a.worstDip, t.at(m).value);
            const double off = std::min(1.0, std::abs((p - q).unit().dot(azimuthal(m))));
            if (s.kind == LineKind::Hatch) {
                a.hatchAngle += deg(std::asin(off));
                ++hatchSeg;
            } else {
                a.crossAngle += deg(std::acos(off));
                ++crossSeg;
            }
        }
    }
    if (a.points) {
        a.distance /= static_cast<double>(a.points);
        a.outside /= static_cast<double>(a.points);
        a.segmentsPerStroke = double(a.points - a.strokes) / double(a.strokes);
    }
    if (hatchSeg) a.hatchAngle /= static_cast<double>(hatchSeg);
    if (crossSeg) a.crossAngle /= static_cast<double>(crossSeg);
    if (hatchPts) a.planeDeviation /= static_cast<double>(hatchPts);
    return a;
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

/// Median seconds of traceStrokes over @a repeat runs, and the last result.
double timeTrace(const Volume& v, const std::vector<Seed>& seeds, double iso, const KernelSpec& k,
                 const TraceOptions& o, int repeat, StrokeSet& out, TraceStats& stats) {
    std::vector<double> t;
    for (int r = 0; r < repeat; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
        out = traceStrokes(v, seeds, iso, k, o, &stats);
        t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    return median(t);
}

/// The accuracy scores as keys of @a row, after the keys it has.
void addAccuracy(Json& row, const Accuracy& a) {
    row["strokes"] = a.strokes;
    row["cross"] = a.crosses;
    row["points"] = a.points;
    row["segments_per_stroke"] = jsonNumber(a.segmentsPerStroke);
    row["distance"] = jsonNumber(a.distance);
    row["outside"] = jsonNumber(a.outside);
    row["hatch_angle"] = jsonNumber(a.hatchAngle);
    row["cross_angle"] = jsonNumber(a.crossAngle);
    row["plane_deviation"] = jsonNumber(a.planeDeviation);
    row["worst_dip"] = jsonNumber(a.worstDip);
}

/// A row of the speed table.
Json speedRow(const std::string& scene, const KernelSpec& kernel, FieldMode mode, int threads,
              std::size_t seeds, const StrokeSet& set, double seconds, const TraceStats& stats) {
    Json row;
    row["scene"] = scene;
    row["kernel"] = kernel.name();
    row["field"] = mode == FieldMode::Exact ? "exact" : "cached";
    row["threads"] = threads;
    row["seeds"] = seeds;
    row["strokes"] = set.strokes.size();
    row["points"] = set.positions.size();
    row["seconds"] = jsonNumber(seconds);
    row["samples"] = stats.fieldSamples;
    row["cache_mib"] = jsonNumber(static_cast<double>(stats.cacheBytes) / 1048576.0);
    return row;
}

}  // namespace

int main(int argc, char** argv) {
    const bench::BenchArgs args = bench::parseBenchArgs(argc, argv);
    const std::string& engine = args.engine;
    const int repeat = args.repeat;
    openvdb::initialize();
    Json doc;

    // Accuracy and the tolerance table: the float torus of the issue and its 8-bit twin (where
    // noise wakes the error control up), default seeds, scored against the exact torus.
    const Scene torus = torusScene(30.0, 12.0);
    const std::vector<Seed> seeds = placeSeeds(torus.volume, torus.hierarchy, 0.0,
                                               KernelSpec{KernelType::BSpline, 1.0}, SeedOptions{});
    Scene torus8;
    torus8.shape = torus.shape;
    torus8.volume = Volume{makeDensity8(torus8.shape), "torus8", Polarity::Density};
    torus8.hierarchy = StatisticsHierarchy::build(torus8.volume, statisticsKernel(torus8.volume));
    torus8.kernel = defaultKernel(torus8.volume);
    const std::vector<Seed> seeds8 =
        placeSeeds(torus8.volume, torus8.hierarchy, 127.5, KernelSpec{KernelType::BSpline, 1.0},
                   SeedOptions{});
    doc["torus_seeds"] = seeds.size();
    // Each tolerance with the default step bounds (chord tolerance 0.02 voxel, steps up to 2
    // voxels), and with the RK4(3) error control alone (no chord bound, steps up to 8).
    const double tolerances[] = {0.0025, 0.005, 0.01, 0.02, 0.05, 0.1};
    Json tolerance = Json::array();
    for (const Scene* sc : {&torus, static_cast<const Scene*>(&torus8)}) {
        const bool eight = sc == &torus8;
        for (double tol : tolerances) {
            for (bool rkOnly : {false, true}) {
                for (FieldMode mode : {FieldMode::Cached, FieldMode::Exact}) {
                    TraceOptions o = TraceOptions::forVolume(sc->volume, HatchingMode::Curvature);
                    o.tolerance = tol;
                    o.field = mode;
                    if (rkOnly) {
                        o.chordTolerance = 1e9;
                        o.maxStep = 8.0;
                    }
                    StrokeSet set;
                    TraceStats stats;
                    const double s =
                        timeTrace(sc->volume, eight ? seeds8 : seeds, eight ? 127.5 : 0.0,
                                  sc->kernel, o, repeat, set, stats);
                    Json row;
                    row["scene"] = eight ? "torus 8-bit" : "torus float level set";
                    row["kernel"] = sc->kernel.name();
                    row["tolerance"] = jsonNumber(tol);
                    row["control"] = rkOnly ? "rk" : "default";
                    row["field"] = mode == FieldMode::Exact ? "exact" : "cached";
                    row["seconds"] = jsonNumber(s);
                    row["rejected"] = stats.rejected;
                    row["steps"] = stats.steps;
                    addAccuracy(row, measure(sc->shape, set));
                    tolerance.push_back(row);
                }
            }
        }
    }
    doc["tolerance"] = tolerance;

    // Closed loops: no turn limit and room to go round; drift is the distance from the
    // seed's meridian plane and the error of the loop's length against 2 pi r.
    {
        TraceOptions o = TraceOptions::forVolume(torus.volume, HatchingMode::Curvature);
        o.maxTurnDegrees = 180.0;
        o.maxLength = 3.0 * 2.0 * M_PI * 12.0;
        o.crossHatch = false;
        const StrokeSet set = traceStrokes(torus.volume, seeds, 0.0, torus.kernel, o);
        std::size_t closed = 0;
        double worstPlane = 0, meanPlane = 0, lengthError = 0, gap = 0;
        for (const Stroke& s : set.strokes) {
            if (!s.closed) continue;
            ++closed;
            const Vec3d first = set.positions[s.first], last = set.positions[s.first + s.count - 1];
            const Vec3d plane = azimuthal(first);
            double len = (first - last).length(), worst = 0;
            for (std::uint32_t i = 0; i < s.count; ++i) {
                const Vec3d p = set.positions[s.first + i];
                worst = std::max(worst, std::abs(p.dot(plane)));
                if (i) len += (p - set.positions[s.first + i - 1]).length();
            }
            worstPlane = std::max(worstPlane, worst);
            meanPlane += worst;
            lengthError += std::abs(len - 2.0 * M_PI * 12.0);
            gap += (first - last).length();
        }
        if (closed) {
            meanPlane /= static_cast<double>(closed);
            lengthError /= static_cast<double>(closed);
            gap /= static_cast<double>(closed);
        }
        Json loops;
        loops["strokes"] = set.strokes.size();
        loops["closed"] = closed;
        loops["mean_worst_plane"] = jsonNumber(meanPlane);
        loops["worst_plane"] = jsonNumber(worstPlane);
        loops["length_error"] = jsonNumber(lengthError);
        loops["closing_step"] = jsonNumber(gap);
        doc["loops"] = loops;
    }

    // Speed: a torus twice the size with a seed in every surface cell (50K+ strokes).
    Json speed = Json::array();
    {
        const Scene big = torusScene(60.0, 24.0);
        SeedOptions dense;
        dense.dense = true;
        const std::vector<Seed> many =
            placeSeeds(big.volume, big.hierarchy, 0.0, KernelSpec{KernelType::BSpline, 1.0}, dense);
        for (FieldMode mode : {FieldMode::Cached, FieldMode::Exact}) {
            for (int threads : {0, 1}) {
                std::unique_ptr<tbb::global_control> limit;
                if (threads)
                    limit = std::make_unique<tbb::global_control>(
                        tbb::global_control::max_allowed_parallelism, threads);
                TraceOptions o = TraceOptions::forVolume(big.volume, HatchingMode::Curvature);
                o.field = mode;
                o.maxSeeds = 0;
                StrokeSet set;
                TraceStats stats;
                const double s =
                    timeTrace(big.volume, many, 0.0, big.kernel, o, repeat, set, stats);
                speed.push_back(speedRow("torus R60 r24 float, a seed per surface cell", big.kernel,
                                         mode, threads, many.size(), set, s, stats));
            }
        }
    }
    if (!engine.empty()) {
        const Volume v = loadVolume(engine, LoadOptions());
        const StatisticsHierarchy h = StatisticsHierarchy::build(v, statisticsKernel(v));
        const std::vector<Seed> s =
            placeSeeds(v, h, 90.0, KernelSpec{KernelType::BSpline, 1.0}, SeedOptions{});
        const KernelSpec k = defaultKernel(v);
        for (FieldMode mode : {FieldMode::Cached, FieldMode::Exact}) {
            for (int threads : {0, 1}) {
                std::unique_ptr<tbb::global_control> limit;
                if (threads)
                    limit = std::make_unique<tbb::global_control>(
                        tbb::global_control::max_allowed_parallelism, threads);
                TraceOptions o = TraceOptions::forVolume(v, HatchingMode::Curvature);
                o.field = mode;
                StrokeSet set;
                TraceStats stats;
                const double sec = timeTrace(v, s, 90.0, k, o, repeat, set, stats);
                speed.push_back(speedRow("engine.nrrd iso 90, default seeds", k, mode, threads,
                                         s.size(), set, sec, stats));
            }
        }
    }
    doc["speed"] = speed;
    std::printf("%s\n", doc.dump(1).c_str());
    return 0;
}
