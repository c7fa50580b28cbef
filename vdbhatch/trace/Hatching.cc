#include <vdbhatch/Error.h>
#include <vdbhatch/Version.h>
#include <vdbhatch/geometry/KernelChoice.h>
#include <vdbhatch/trace/Hatching.h>
#include <vdbhatch/util/Allocator.h>
#include <vdbhatch/util/Json.h>
#include <vdbhatch/util/Memory.h>
#include <vdbhatch/util/Stopwatch.h>

#include <algorithm>
#include <chrono>
#include <cstdio>

namespace vdbhatch {

const char* hatchStageName(HatchStage stage) {
    switch (stage) {
        case HatchStage::Hierarchy:
            return "hierarchy";
        case HatchStage::Seeding:
            return "seeding";
        case HatchStage::Tracing:
            return "tracing";
        case HatchStage::Lines:
            return "lines";
    }
    return "?";
}

std::string hatchOptionsJson(const HatchOptions& o, const std::string& fingerprint) {
    const TraceOptions& t = o.trace;
    Json j;
    j["vdbhatch"] = kVersion;  // the version that traced them
    j["kernel"] = o.kernel.name();
    j["density"] = jsonNumber(o.seeds.density);
    j["dense"] = o.seeds.dense;
    j["min_curvature"] = jsonNumber(o.seeds.minMeanCurvature);
    j["seed"] = o.seeds.userSeed;
    j["tolerance"] = jsonNumber(t.tolerance);
    j["min_step"] = jsonNumber(t.minStep);
    j["max_step"] = jsonNumber(t.maxStep);
    j["min_length"] = jsonNumber(t.minLength);
    j["max_length"] = jsonNumber(t.maxLength);
    j["front_offset"] = jsonNumber(t.frontOffset);
    j["chord_tolerance"] = jsonNumber(t.chordTolerance);
    j["min_anisotropy"] = jsonNumber(t.minAnisotropy);
    j["min_relative_anisotropy"] = jsonNumber(t.minRelativeAnisotropy);
    j["max_turn"] = jsonNumber(t.maxTurnDegrees);
    j["cross"] = t.crossHatch;
    j["light"] = {jsonNumber(t.light[0]), jsonNumber(t.light[1]), jsonNumber(t.light[2])};
    j["cross_angle"] = jsonNumber(t.crossAngleDegrees);
    j["cross_length"] = jsonNumber(t.crossLength);
    j["orientation"] = t.orientation == StrokeOrientation::Cylindrical ? "cylindrical" : "seed";
    j["field"] = t.field == FieldMode::Exact ? "exact" : "cached";
    j["max_strokes"] = t.maxSeeds;
    j["hatching"] = hatchingModeName(t.hatching);
    if (t.hatching == HatchingMode::Tone) {
        j["spacing"] = jsonNumber(t.tone.spacing);
        j["smoothing"] = jsonNumber(t.smoothing);
        j["tone_layers"] = t.tone.layers;
        j["tone_gamma"] = jsonNumber(t.tone.gamma);
    }
    j["lines"] = featureLinesName(o.lines);
    if (o.lines.ridges || o.lines.valleys) {
        j["line_strength"] = jsonNumber(o.lines.minStrength);
        j["line_anisotropy"] = jsonNumber(o.lines.minAnisotropy);
        j["line_prominence"] = jsonNumber(o.lines.minProminence);
        j["line_kernel"] = featureLineKernel(o.kernel).name();
        j["line_min_length"] = jsonNumber(o.lines.minLengthVoxels);
    }
    if (!fingerprint.empty()) j["volume_fingerprint"] = fingerprint;
    return j.dump();
}

const char* hatchingModeName(HatchingMode mode) {
    return mode == HatchingMode::Tone ? "tone" : "curvature";
}

HatchingMode parseHatchingMode(const std::string& name) {
    for (HatchingMode m : {HatchingMode::Tone, HatchingMode::Curvature}) {
        if (name == hatchingModeName(m)) return m;
    }
    throw usageError("--hatching must be tone or curvature, not '" + name + "'");
}

SeedOptions candidateOptions(const SeedOptions& seeds, const TraceOptions& trace,
                             const Volume& volume) {
    SeedOptions o = seeds;
    const double voxel = LinearMap(volume.grid->transform()).minVoxelSize();
    const double spacing = trace.tone.spacing > 0.0 ? trace.tone.spacing : voxel;
    o.density = std::clamp(1.5 * voxel * voxel / (spacing * spacing), 0.05, 1.0);
    o.dense = false;
    o.minMeanCurvature = 0.0;  // flat faces carry tone too
    return o;
}

std::optional<KernelSpec> tracedKernel(const StrokeSource& source) {
    const Json options = Json::parse(source.options, nullptr, /*allow_exceptions=*/false);
    if (!options.is_object() || !options.contains("kernel") || !options.at("kernel").is_string()) {
        return std::nullopt;
    }
    try {
        return KernelSpec::parse(options.at("kernel").get<std::string>());
    } catch (const Error&) {
        return std::nullopt;
    }
}

namespace {

bool hasFeatureLines(const HatchOptions& options) {
    return options.lines.ridges || options.lines.valleys;
}

/// Seeds on the surface from the hierarchy, into @a r.
std::vector<Seed> seedSurface(const Volume& volume, const StatisticsHierarchy& h, double iso,
                              const HatchOptions& options, HatchReport& r,
                              const HatchProgress& progress) {
    if (progress) progress(HatchStage::Seeding, 0.0);
    const auto t0 = std::chrono::steady_clock::now();
    // Placement needs only value and gradient near the surface, and the tracer re-projects
    // every seed with its own kernel: the cheap B-spline is enough here.
    const SeedOptions seeding = options.trace.hatching == HatchingMode::Tone
                                    ? candidateOptions(options.seeds, options.trace, volume)
                                    : options.seeds;
    std::vector<Seed> seeds =
        placeSeeds(volume, h, iso, KernelSpec{KernelType::BSpline, 1.0}, seeding, &r.seedStats);
    r.seeds = seeds.size();
    r.seedingSeconds = secondsSince(t0);
    if (progress) progress(HatchStage::Seeding, 1.0);
    return seeds;
}

/// The strokes from @a seeds, and the feature lines, into @a r. The seeds are the tracer's
/// to thin and free. @a fingerprint is the volume's as loaded; @a band, where the grid was
/// trimmed, the surface's band it was trimmed by (trimToTracingReach), which the lines use.
StrokeSet traceSurface(const Volume& volume, std::vector<Seed> seeds, double iso,
                       const HatchOptions& options, HatchReport& r, const HatchProgress& progress,
                       FieldCache* cache, const std::string& fingerprint,
                       std::optional<SurfaceBand> band) {
    auto tell = [&](HatchStage s, double f) {
        if (progress) progress(s, f);
    };
    tell(HatchStage::Tracing, 0.0);
    auto t0 = std::chrono::steady_clock::now();
    StrokeSet set = traceStrokes(
        volume, std::move(seeds), iso, options.kernel, options.trace, &r.traceStats,
        [&](double f) { tell(HatchStage::Tracing, f); }, cache);
    r.fieldSeconds = r.traceStats.fieldSeconds;
    r.tracingSeconds = secondsSince(t0) - r.fieldSeconds;
    tell(HatchStage::Tracing, 1.0);
    // Under ranks the first writes the file: the others skip the lines.
    if (firstRank(options.trace.ranks) && hasFeatureLines(options)) {
        tell(HatchStage::Lines, 0.0);
        t0 = std::chrono::steady_clock::now();
        if (!band) band = surfaceBand(*volume.grid, options.kernel, iso);
        checkRoomFor(options.trace.memoryLimit, "the feature lines", "the reconstructed surface",
                     reconstructedSurfaceBytes(*band));
        const openvdb::FloatGrid::Ptr surface =
            reconstructedSurface(*volume.grid, options.kernel, *band);
        band.reset();
        appendStrokes(set, traceFeatureLines(volume, *surface, iso, options.kernel, options.lines,
                                             &r.lineStats, MeshRegions::kDefaultLog2,
                                             options.trace.memoryLimit));
        r.lineSeconds = secondsSince(t0);
        tell(HatchStage::Lines, 1.0);
    }
    // Strokes ride just outside the surface, and the kernel's reach puts a cut face's surface
    // a little past the crop: cut, so that no stroke lies outside it.
    if (!volume.crop.empty()) set = clipStrokes(set, volume.crop);
    set.source.options = hatchOptionsJson(options, fingerprint);
    return set;
}

/// hatchVolume, trimming the grid to what tracing reads with @a trim.
StrokeSet hatchWith(const Volume& volume, bool trim, double iso, const HatchOptions& options,
                    HatchReport* report, const HatchProgress& progress) {
    HatchReport r;
    r.kernel = options.kernel;
    std::vector<Seed> seeds;
    {
        if (progress) progress(HatchStage::Hierarchy, 0.0);
        const auto t0 = std::chrono::steady_clock::now();
        // The memory limit binds the hierarchy too: one it cannot keep is refused before it
        // is built, not once tracing finds the process past it.
        const StatisticsHierarchy h =
            StatisticsHierarchy::build(volume, statisticsKernel(volume), options.trace.memoryLimit);
        r.hierarchySeconds = secondsSince(t0);
        r.hierarchyPasses = h.passCount();
        if (progress) progress(HatchStage::Hierarchy, 1.0);
        seeds = seedSurface(volume, h, iso, options, r, progress);
    }  // the hierarchy is done with: its memory goes back before tracing takes its own
    if (seeds.empty()) r.noSeeds = whyNoSeeds(volume, iso);
    const std::string fingerprint = volumeFingerprint(*volume.grid);
    std::optional<SurfaceBand> band;
    if (trim && !seeds.empty()) {
        // Nothing after the seeds reads the grid beyond the surface's reach: what lies past it
        // goes back to the system before the field cache takes its memory.
        const auto t0 = std::chrono::steady_clock::now();
        // The lines mesh the surface of the band itself; the trim alone does with a looser one.
        const bool lines = hasFeatureLines(options);
        band = trimToTracingReach(*volume.grid, options.kernel,
                                  lines ? surfaceBand(*volume.grid, options.kernel, iso)
                                        : leafRangeBand(*volume.grid, options.kernel, iso));
        r.leaves = band->tiles.size() + band->trimmed.size();
        r.trimmedLeaves = band->trimmed.size();
        if (!lines) band.reset();
        releaseFreedMemory();
        r.trimSeconds = secondsSince(t0);
    }
    StrokeSet set = traceSurface(volume, std::move(seeds), iso, options, r, progress, nullptr,
                                 fingerprint, std::move(band));
    if (report) *report = r;
    return set;
}

}  // namespace

std::string whyNoSeeds(const Volume& volume, double iso) {
    float lo = volume.grid->background(), hi = lo;
    for (auto it = volume.grid->cbeginValueOn(); it; ++it) {
        lo = std::min(lo, *it);
        hi = std::max(hi, *it);
    }
    char text[160];
    if (iso < lo || iso > hi) {
        std::snprintf(text, sizeof text, "no seeds: iso %g is outside the values, %g .. %g", iso,
                      double(lo), double(hi));
    } else {
        std::snprintf(text, sizeof text,
                      "no seeds on the surface at iso %g, though the values span %g .. %g: the "
                      "surface is smaller than a voxel or lies on a plateau",
                      iso, double(lo), double(hi));
    }
    return text;
}

StrokeSet hatchVolume(const Volume& volume, double iso, const HatchOptions& options,
                      HatchReport* report, const HatchProgress& progress) {
    return hatchWith(volume, false, iso, options, report, progress);
}

StrokeSet hatchVolume(Volume&& volume, double iso, const HatchOptions& options, HatchReport* report,
                      const HatchProgress& progress) {
    return hatchWith(volume, true, iso, options, report, progress);
}

StrokeSet hatchVolume(const Volume& volume, const StatisticsHierarchy& h, double iso,
                      const HatchOptions& options, HatchReport* report,
                      const HatchProgress& progress, FieldCache* cache) {
    HatchReport r;
    r.kernel = options.kernel;
    r.hierarchyPasses = h.passCount();
    std::vector<Seed> seeds = seedSurface(volume, h, iso, options, r, progress);
    StrokeSet set = traceSurface(volume, std::move(seeds), iso, options, r, progress, cache,
                                 volumeFingerprint(*volume.grid), std::nullopt);
    if (report) *report = r;
    return set;
}

}  // namespace vdbhatch
