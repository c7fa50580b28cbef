#include "Hatching.h"

#include <chrono>
#include <cstdio>

#include "Error.h"
#include "KernelChoice.h"
#include "Stopwatch.h"

namespace vdbhatch {

const char* hatchStageName(HatchStage stage) {
    switch (stage) {
        case HatchStage::Hierarchy: return "hierarchy";
        case HatchStage::Seeding: return "seeding";
        case HatchStage::Tracing: return "tracing";
    }
    return "?";
}

std::string hatchOptionsJson(const HatchOptions& o) {
    const TraceOptions& t = o.trace;
    char buf[1024];
    std::snprintf(
        buf, sizeof(buf),
        "{\"kernel\":\"%s\",\"density\":%.9g,\"dense\":%s,\"min_curvature\":%.9g,\"seed\":%llu,"
        "\"tolerance\":%.9g,\"min_step\":%.9g,\"max_step\":%.9g,\"min_length\":%.9g,"
        "\"max_length\":%.9g,\"front_offset\":%.9g,\"chord_tolerance\":%.9g,\"min_anisotropy\":%.9g,\"min_relative_anisotropy\":%.9g,\"max_turn\":%.9g,"
        "\"cross\":%s,\"light\":[%.9g,%.9g,%.9g],\"cross_angle\":%.9g,\"cross_length\":%.9g,"
        "\"orientation\":\"%s\",\"field\":\"%s\",\"max_strokes\":%zu}",
        o.kernel.name().c_str(), o.seeds.density, o.seeds.dense ? "true" : "false",
        o.seeds.minMeanCurvature, static_cast<unsigned long long>(o.seeds.userSeed), t.tolerance,
        t.minStep, t.maxStep, t.minLength, t.maxLength, t.frontOffset, t.chordTolerance,
        t.minAnisotropy, t.minRelativeAnisotropy, t.maxTurnDegrees, t.crossHatch ? "true" : "false", t.light[0], t.light[1], t.light[2],
        t.crossAngleDegrees, t.crossLength,
        t.orientation == StrokeOrientation::Cylindrical ? "cylindrical" : "seed",
        t.field == FieldMode::Exact ? "exact" : "cached", t.maxSeeds);
    return buf;
}

std::optional<KernelSpec> tracedKernel(const StrokeSource& source) {
    const std::string key = "\"kernel\":\"";
    const std::size_t at = source.options.find(key);
    if (at == std::string::npos) return std::nullopt;
    const std::size_t end = source.options.find('"', at + key.size());
    if (end == std::string::npos) return std::nullopt;
    try {
        return KernelSpec::parse(source.options.substr(at + key.size(), end - at - key.size()));
    } catch (const Error&) {
        return std::nullopt;
    }
}

StrokeSet hatchVolume(const Volume& volume, double iso, const HatchOptions& options,
                      HatchReport* report, const HatchProgress& progress) {
    if (progress) progress(HatchStage::Hierarchy, 0.0);
    const auto t0 = std::chrono::steady_clock::now();
    const StatisticsHierarchy h = StatisticsHierarchy::build(volume, statisticsKernel(volume));
    const double seconds = secondsSince(t0);
    if (progress) progress(HatchStage::Hierarchy, 1.0);
    StrokeSet set = hatchVolume(volume, h, iso, options, report, progress);
    if (report) report->hierarchySeconds = seconds;
    return set;
}

StrokeSet hatchVolume(const Volume& volume, const StatisticsHierarchy& h, double iso,
                      const HatchOptions& options, HatchReport* report,
                      const HatchProgress& progress) {
    HatchReport r;
    r.kernel = options.kernel;
    auto tell = [&](HatchStage s, double f) {
        if (progress) progress(s, f);
    };
    tell(HatchStage::Seeding, 0.0);
    auto t0 = std::chrono::steady_clock::now();
    // Placement needs only value and gradient near the surface, and the tracer re-projects
    // every seed with its own kernel: the cheap B-spline is enough here.
    const std::vector<Seed> seeds = placeSeeds(volume, h, iso, KernelSpec{KernelType::BSpline, 1.0},
                                               options.seeds, &r.seedStats);
    r.seeds = seeds.size();
    r.seedingSeconds = secondsSince(t0);
    tell(HatchStage::Seeding, 1.0);

    tell(HatchStage::Tracing, 0.0);
    t0 = std::chrono::steady_clock::now();
    StrokeSet set = traceStrokes(volume, seeds, iso, options.kernel, options.trace,
                                 &r.traceStats, [&](double f) { tell(HatchStage::Tracing, f); });
    r.tracingSeconds = secondsSince(t0);
    tell(HatchStage::Tracing, 1.0);
    set.source.options = hatchOptionsJson(options);
    if (report) *report = r;
    return set;
}

}  // namespace vdbhatch
