// `vdb_hatch hatch`: the converter's main job, volume in, stroke file out.
#include <tbb/global_control.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/geometry/KernelChoice.h>
#include <vdbhatch/trace/Hatching.h>
#include <vdbhatch/trace/StrokeFile.h>
#include <vdbhatch/util/AtomicFile.h>
#include <vdbhatch/util/Json.h>
#include <vdbhatch/util/Memory.h>
#include <vdbhatch/util/Stopwatch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>

#include "Commands.h"
#include "Mpi.h"
#include "Progress.h"
#include "VolumeOptions.h"

namespace vdbhatch::cli {

namespace {

/// What `--lines` is when not given (docs/FEATURES.md says why).
constexpr const char* kDefaultLines = "none";

/// Options given in world units; NaN where the user left the voxel-based default.
struct Lengths {
    double tolerance = NAN, minStep = NAN, maxStep = NAN, minLength = NAN, maxLength = NAN;
    double minAnisotropy = NAN;  ///< 1 / world units
    double spacing = NAN, smoothing = NAN;
};

struct HatchCommandOptions {
    VolumeOptions volume;
    KernelOption kernel;
    MemoryOption memory;
    double iso = NAN;
    std::string output, report;
    int threads = 0;
    bool quiet = false, noCross = false;
    std::vector<double> light;
    std::string orientation = "seed", field = "cached", hatching = "tone";
    std::string lines = kDefaultLines;
    double lineStrength = FeatureLineOptions{}.minStrength;
    SeedOptions seeds;
    Lengths lengths;
    TraceOptions trace;               // angles and counts; lengths come from Lengths
    std::vector<CLI::Option*> given;  // the length options, to refuse an explicit "nan"
};

void requirePositive(double v, const char* name) {
    if (!std::isnan(v) && !(v > 0.0 && std::isfinite(v))) {
        throw usageError(std::string(name) + " must be a positive number");
    }
}

/// Checks every option before any work, so a typo costs nothing.
void checkOptions(const HatchCommandOptions& o) {
    if (!std::isfinite(o.iso)) throw usageError("--iso must be a finite number");
    checkSeedDensity(o.seeds.density);
    if (!(o.seeds.minMeanCurvature >= 0.0)) throw usageError("--min-curvature must be >= 0");
    const Lengths& l = o.lengths;
    requirePositive(l.tolerance, "--tolerance");
    requirePositive(l.minStep, "--min-step");
    requirePositive(l.maxStep, "--max-step");
    requirePositive(l.maxLength, "--max-length");
    if (!std::isnan(l.minLength) && !(l.minLength >= 0.0 && std::isfinite(l.minLength))) {
        throw usageError("--min-length must be a non-negative number");
    }
    if (!std::isnan(l.minAnisotropy) &&
        !(l.minAnisotropy >= 0.0 && std::isfinite(l.minAnisotropy))) {
        throw usageError("--min-anisotropy must be a non-negative number");
    }
    if (!(o.trace.minRelativeAnisotropy >= 0.0 && o.trace.minRelativeAnisotropy <= 1.0)) {
        throw usageError("--min-relative-anisotropy must be in [0, 1]");
    }
    if (!(o.trace.maxTurnDegrees > 0.0 && o.trace.maxTurnDegrees <= 180.0)) {
        throw usageError("--max-turn must be in (0, 180] degrees");
    }
    if (!(o.trace.crossAngleDegrees >= 0.0 && o.trace.crossAngleDegrees <= 180.0)) {
        throw usageError("--cross-angle must be in [0, 180] degrees");
    }
    if (!(o.trace.crossLength > 0.0 && o.trace.crossLength <= 1.0)) {
        throw usageError("--cross-length must be in (0, 1]");
    }
    lightOption(o.light);
    if (o.threads < 0) throw usageError("--threads must be >= 0");
    if (o.orientation != "seed" && o.orientation != "cylindrical") {
        throw usageError("--orientation must be seed or cylindrical, not '" + o.orientation + "'");
    }
    if (o.field != "cached" && o.field != "exact") {
        throw usageError("--field must be cached or exact, not '" + o.field + "'");
    }
    if (parseHatchingMode(o.hatching) == HatchingMode::Tone && o.field == "exact") {
        throw usageError(
            "--field exact needs --hatching curvature (tone hatching's field is the "
            "cached one)");
    }
    requirePositive(l.spacing, "--line-spacing");
    requirePositive(l.smoothing, "--smoothing");
    if (o.trace.tone.layers != 1 && o.trace.tone.layers != 2) {
        throw usageError("--tone-layers must be 1 or 2");
    }
    if (!(o.trace.tone.gamma > 0.0 && o.trace.tone.gamma <= 10.0)) {
        throw usageError("--tone-gamma must be in (0, 10]");
    }
    FeatureLineOptions lines;
    parseFeatureLines(o.lines, lines);
    if (!(o.lineStrength >= 0.0 && std::isfinite(o.lineStrength))) {
        throw usageError("--line-strength must be a non-negative number");
    }
    o.memory.bytes();
    checkOutputPath(o.output, o.volume.path);
    if (!o.report.empty()) {
        checkOutputPath(o.report, o.volume.path);
        checkDistinctOutputs(o.report, o.output, "--report and -o");
    }
}

/// TraceOptions for the loaded grid: voxel-based defaults, then what the user gave.
/// The smallest --min-step and --tolerance, in voxels.
constexpr double kSmallestStepVoxels = 1e-3, kSmallestToleranceVoxels = 1e-4;

/// @a v as a short decimal for messages.
std::string formatNumber(double v) {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%g", v);
    return buffer;
}

TraceOptions resolveTrace(const HatchCommandOptions& o, const Volume& volume) {
    const HatchingMode mode = parseHatchingMode(o.hatching);
    TraceOptions t = TraceOptions::forVolume(volume, mode);
    auto set = [](double& field, double v) {
        if (!std::isnan(v)) field = v;
    };
    if (!std::isnan(o.lengths.spacing)) {
        t.tone.spacing = o.lengths.spacing;
        // Tone strokes' lengths follow the spacing unless given themselves.
        if (mode == HatchingMode::Tone) {
            t.maxLength = 12.0 * t.tone.spacing;
            t.minLength = t.tone.spacing;
        }
    }
    set(t.smoothing, o.lengths.smoothing);
    t.tone.layers = o.trace.tone.layers;
    t.tone.gamma = o.trace.tone.gamma;
    set(t.tolerance, o.lengths.tolerance);
    set(t.minStep, o.lengths.minStep);
    set(t.maxStep, o.lengths.maxStep);
    set(t.minLength, o.lengths.minLength);
    set(t.maxLength, o.lengths.maxLength);
    set(t.minAnisotropy, o.lengths.minAnisotropy);
    if (t.minStep > t.maxStep) throw usageError("--min-step must not exceed --max-step");
    // Work bounded by the volume, not by an option (issue 18, row 11): a step of 1e-300 took
    // 40 s and 524 MB on an 85K-voxel torus. The floors sit far below the defaults (0.05 and
    // 0.01 voxel) and above what float positions resolve.
    const double voxel = LinearMap(volume.grid->transform()).minVoxelSize();
    const auto atLeast = [&](double value, double voxels, const char* name) {
        if (value < voxels * voxel) {
            throw usageError(std::string(name) + " must be at least " + formatNumber(voxels) +
                             " voxel (" + formatNumber(voxels * voxel) + " world units here)");
        }
    };
    atLeast(t.minStep, kSmallestStepVoxels, "--min-step");
    atLeast(t.tolerance, kSmallestToleranceVoxels, "--tolerance");
    t.maxTurnDegrees = o.trace.maxTurnDegrees;
    t.minRelativeAnisotropy = o.trace.minRelativeAnisotropy;
    t.crossHatch = !o.noCross;
    if (!o.light.empty()) t.light = openvdb::Vec3d(o.light[0], o.light[1], o.light[2]);
    t.crossAngleDegrees = o.trace.crossAngleDegrees;
    t.crossLength = o.trace.crossLength;
    t.maxSeeds = o.trace.maxSeeds;
    t.orientation =
        o.orientation == "cylindrical" ? StrokeOrientation::Cylindrical : StrokeOrientation::Seed;
    t.field = o.field == "exact" ? FieldMode::Exact : FieldMode::Cached;
    return t;
}

struct Summary {
    std::size_t strokes = 0, crosses = 0, points = 0, bytes = 0;
    double loadSeconds = 0, writeSeconds = 0, totalSeconds = 0;
    // The volume as loaded, before hatching let go of what it does not reach.
    std::string grid;
    Polarity polarity = Polarity::Density;
    std::size_t volumeBytes = 0, activeVoxels = 0;
};

void writeReport(std::ostream& out, const HatchCommandOptions& o, const HatchReport& r,
                 const Summary& s, const std::string& options) {
    const TraceStats& t = r.traceStats;
    const double segments = s.strokes ? double(s.points - s.strokes) / double(s.strokes) : 0.0;
    Json j;
    j["input"] = o.volume.path;
    j["grid"] = s.grid;
    j["iso"] = o.iso;
    j["polarity"] = polarityName(s.polarity);
    j["output"] = o.output;
    j["options"] = Json::parse(options);
    j["seeds"] = r.seeds;
    j["strokes"] = s.strokes;
    j["cross_hatches"] = s.crosses;
    j["ridges"] = r.lineStats.kept[0];
    j["valleys"] = r.lineStats.kept[1];
    if (o.lines != "none") {
        const FeatureLineStats& l = r.lineStats;
        j["lines"] = {{"mesh_vertices", l.meshVertices},
                      {"mesh_triangles", l.meshTriangles},
                      {"candidates", l.candidates},
                      {"segments", l.segments},
                      {"curves", l.curves},
                      {"runs", l.runs},
                      {"seconds",
                       {{"mesh", l.meshSeconds},
                        {"vertices", l.vertexSeconds},
                        {"measure", l.measureSeconds}}}};
    }
    j["points"] = s.points;
    j["mean_segments_per_stroke"] = segments;
    j["bytes"] = s.bytes;
    j["seeds_without_stroke"] = t.seedsWithout;
    j["seeds_rejected"] = t.rejectedSeeds;
    j["strokes_too_short"] = t.tooShort;
    j["steps"] = t.steps;
    j["rejected_steps"] = t.rejected;
    j["field_samples"] = t.fieldSamples;
    j["cache_blocks"] = t.cacheBlocks;
    j["cache_bytes"] = t.cacheBytes;
    j["cache_limit"] = t.cacheLimit;
    j["cache_evictions"] = t.cacheEvictions;
    j["cache_completions"] = t.cacheCompletions;
    j["memory_limit"] = o.memory.bytes();
    j["hierarchy_passes"] = r.hierarchyPasses;
    j["ranks"] = worldSize();
    j["volume_bytes"] = s.volumeBytes;
    j["active_voxels"] = s.activeVoxels;
    j["leaves"] = r.leaves;
    j["trimmed_leaves"] = r.trimmedLeaves;
    j["peak_bytes"] = peakResidentBytes();
    if (parseHatchingMode(o.hatching) == HatchingMode::Tone) {
        const CoherenceStats& c = t.coherence;
        j["field"] = {{"blocks", c.blocks},
                      {"band_voxels", c.bandVoxels},
                      {"confident_voxels", c.confidentVoxels},
                      {"cells", c.cells},
                      {"isophote_cells", c.isophoteCells},
                      {"sweeps", c.iterations},
                      {"cell_voxels", c.cellVoxels},
                      {"label_sweeps", c.labelSweeps}};
    }
    Json& stops = j["stops"] = Json::object();
    for (std::size_t i = 0; i < t.stops.size(); ++i)
        stops[stopReasonName(StopReason(i))] = t.stops[i];
    j["seconds"] = {
        {"load", s.loadSeconds},   {"hierarchy", r.hierarchySeconds}, {"seeding", r.seedingSeconds},
        {"field", r.fieldSeconds}, {"trim", r.trimSeconds},           {"tracing", r.tracingSeconds},
        {"lines", r.lineSeconds},  {"write", s.writeSeconds},         {"total", s.totalSeconds}};
    out << j.dump(2) << "\n";
}

}  // namespace

Runner addHatchCommand(CLI::App& cmd) {
    auto o = std::make_shared<HatchCommandOptions>();
    o->volume.addTo(cmd);
    o->kernel.addTo(cmd, "chosen from the data, as `vdb_hatch info` prints");
    o->memory.addTo(cmd);
    cmd.add_option("--iso", o->iso, "iso-value of the surface to hatch")
        ->required()
        ->check(CLI::Number);  // an empty string would read as 0
    cmd.add_option("-o,--output", o->output, "stroke file to write (.strokes, docs/FORMAT.md)")
        ->required();
    cmd.add_option("--report", o->report, "also write the summary as JSON to this file");
    cmd.add_option("--threads", o->threads, "worker threads (default 0: all cores)")
        ->capture_default_str();
    cmd.add_flag("--quiet", o->quiet, "no progress display and no summary");
    cmd.add_option("--hatching", o->hatching,
                   "tone (evenly spaced strokes along a coherent direction field, as dense as "
                   "the shading under --light is dark; docs/TONE.md) or curvature (the paper's: "
                   "a stroke from every seed along e1 where it is well defined)")
        ->capture_default_str();
    o->given.push_back(cmd.add_option(
        "--line-spacing", o->lengths.spacing,
        "tone: distance between lines of one layer where the tone is darkest, world units "
        "(default: 1/150 of the volume's diagonal, at least a voxel); strokes then reach 12 "
        "and are kept from 1 spacing unless --max-length and --min-length say otherwise"));
    o->given.push_back(cmd.add_option(
        "--smoothing", o->lengths.smoothing,
        "tone: the direction field's smoothing scale, world units (default: 4 voxels for "
        "quantized or noisy data, 2 otherwise)"));
    cmd.add_option("--tone-layers", o->trace.tone.layers,
                   "tone: 1 (hatches alone) or 2 (cross-hatches over them in the darker half)")
        ->capture_default_str();
    cmd.add_option("--tone-gamma", o->trace.tone.gamma,
                   "tone: darkness^gamma is the target tone; above 1 lightens the mid tones")
        ->capture_default_str();
    cmd.add_option("--density", o->seeds.density,
                   "curvature: mean seed probability over the cells the surface passes through "
                   "(more where it is steep and bent); tone hatching places its own candidates")
        ->capture_default_str();
    cmd.add_flag("--dense", o->seeds.dense,
                 "curvature: a seed in every cell the surface passes through");
    cmd.add_option("--min-curvature", o->seeds.minMeanCurvature,
                   "curvature: skip regions whose max |mean curvature| x voxel size is below this")
        ->capture_default_str();
    cmd.add_option("--seed", o->seeds.userSeed, "user seed of the per-cell hash")
        ->check(CLI::NonNegativeNumber)  // unsigned: -1 would wrap around
        ->capture_default_str();
    cmd.add_option(
           "--max-strokes", o->trace.maxSeeds,
           "trace at most this many seeds, an even and stable subset (0: no limit); each seed "
           "gives a hatch and possibly a cross-hatch (tone: at most 4x this many candidates)")
        ->check(CLI::NonNegativeNumber)
        ->capture_default_str();
    o->given.push_back(cmd.add_option("--max-length", o->lengths.maxLength,
                                      "longest stroke, world units (default: tone 12 spacings, "
                                      "curvature 12 voxels)"));
    o->given.push_back(
        cmd.add_option("--min-length", o->lengths.minLength,
                       "shorter strokes are dropped, world units (default: tone 1 spacing, "
                       "curvature 2 voxels)"));
    o->given.push_back(
        cmd.add_option("--tolerance", o->lengths.tolerance,
                       "RK4(3) error bound per step, world units (default: 0.01 voxel)"));
    o->given.push_back(cmd.add_option("--min-step", o->lengths.minStep,
                                      "smallest step, world units (default: 0.05 voxel)"));
    o->given.push_back(cmd.add_option("--max-step", o->lengths.maxStep,
                                      "largest step, world units (default: 2 voxels)"));
    o->given.push_back(
        cmd.add_option("--min-anisotropy", o->lengths.minAnisotropy,
                       "curvature: strokes only where |k1 - k2| is at least this; tone: the "
                       "field keeps the principal directions where |k1 - k2| is over twice "
                       "this, and fills in below it; 1 / world units (default: 1 / 16 voxels for "
                       "quantized or noisy data, 1 / 256 voxels otherwise)"));
    cmd.add_option("--min-relative-anisotropy", o->trace.minRelativeAnisotropy,
                   "... and |k1 - k2| at least this fraction of |k1| (0 to 1)")
        ->capture_default_str();
    cmd.add_option("--max-turn", o->trace.maxTurnDegrees,
                   "end a stroke where its direction turned this many degrees from the seed's")
        ->capture_default_str();
    cmd.add_flag("--no-cross", o->noCross, "no cross-hatches");
    cmd.add_option("--lines", o->lines,
                   "feature lines added to the strokes, independent of the view: ridges, "
                   "valleys (comma-separated) or none; where |k1| peaks along e1 on convex "
                   "(ridges) and concave (valleys) parts, such as machined edges and creases "
                   "(docs/FEATURES.md)")
        ->capture_default_str();
    cmd.add_option("--line-strength", o->lineStrength,
                   "keep a ridge or valley line when the integral of |k1| along it reaches "
                   "this many radians (larger: fewer, stronger lines)")
        ->capture_default_str();
    cmd.add_option(
           "--light", o->light,
           "direction towards the light, world space (default -0.3 -0.8 0.5, as the viewer's)")
        ->expected(3);
    cmd.add_option("--cross-angle", o->trace.crossAngleDegrees,
                   "curvature: cross-hatch seeds whose normal is more than this many degrees from "
                   "the light (tone hatching cross-hatches where the tone asks for it)")
        ->capture_default_str();
    cmd.add_option("--cross-length", o->trace.crossLength,
                   "cross-hatch length (and minimum length) as a fraction of the hatch's")
        ->capture_default_str();
    cmd.add_option("--orientation", o->orientation,
                   "forward direction of each stroke: seed (the field's sign at the seed) or "
                   "cylindrical (circles around the world z axis, the paper's reference field)")
        ->capture_default_str();
    cmd.add_option("--field", o->field,
                   "cached (kernel at voxels of the blocks strokes visit, trilinear between) or "
                   "exact (kernel at every sample; slower; curvature hatching only)")
        ->capture_default_str();
    return [o] {
        // NaN marks "not given" in Lengths, so a NaN the user typed must be caught here.
        const std::vector<double*> values = {&o->lengths.spacing,   &o->lengths.smoothing,
                                             &o->lengths.maxLength, &o->lengths.minLength,
                                             &o->lengths.tolerance, &o->lengths.minStep,
                                             &o->lengths.maxStep,   &o->lengths.minAnisotropy};
        for (std::size_t i = 0; i < o->given.size(); ++i) {
            if (o->given[i]->count() > 0 && std::isnan(*values[i])) {
                throw usageError(o->given[i]->get_name() + " must be a number, not nan");
            }
        }
        checkOptions(*o);
        const std::optional<KernelSpec> chosen = o->kernel.parse();
        std::unique_ptr<tbb::global_control> threads;
        if (o->threads > 0) {
            threads = std::make_unique<tbb::global_control>(
                tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(o->threads));
        }
        const auto start = std::chrono::steady_clock::now();
        // Under mpirun every rank traces its share and the first writes the outputs.
        Ranks* const ranks = worldRanks();
        const bool writes = firstRank(ranks);
        const bool quiet = o->quiet || !writes;
        ProgressLine line(quiet);
        line.update("load", 0.0);
        Summary summary;
        const std::size_t memoryLimit = o->memory.bytes();
        Volume volume = o->volume.load(memoryLimit);
        MemoryOption::checkHeld(memoryLimit, "the volume");
        summary.loadSeconds = secondsSince(start);

        HatchOptions options;
        options.kernel = chosen ? *chosen : defaultKernel(volume);
        options.seeds = o->seeds;
        options.trace = resolveTrace(*o, volume);
        options.trace.memoryLimit = memoryLimit;
        options.trace.ranks = ranks;
        parseFeatureLines(o->lines, options.lines);
        options.lines.minStrength = o->lineStrength;
        summary.grid = volume.name;
        summary.polarity = volume.polarity;
        summary.volumeBytes = volume.grid->memUsage();
        summary.activeVoxels = volume.grid->activeVoxelCount();
        HatchReport report;
        // Given up to hatching, which lets go of what tracing cannot reach.
        StrokeSet set =
            hatchVolume(std::move(volume), o->iso, options, &report,
                        [&](HatchStage s, double f) { line.update(hatchStageName(s), f); });
        if (!writes) return;
        line.update("write", 0.0);
        auto t0 = std::chrono::steady_clock::now();
        // Both outputs are finished before either is committed: a report that cannot be
        // written leaves no stroke file behind (issue 18, row 6).
        AtomicFile strokes(o->output, o->volume.path);
        const std::vector<unsigned char> bytes = encodeStrokeFile(set);
        strokes.stream().write(reinterpret_cast<const char*>(bytes.data()),
                               static_cast<std::streamsize>(bytes.size()));
        strokes.finish();
        summary.bytes = bytes.size();
        summary.writeSeconds = secondsSince(t0);
        summary.totalSeconds = secondsSince(start);
        line.finish();
        summary.strokes = set.strokes.size();
        summary.crosses = set.crossCount();
        summary.points = set.positions.size();
        std::optional<AtomicFile> json;
        if (!o->report.empty()) {
            json.emplace(o->report, o->volume.path);
            writeReport(json->stream(), *o, report, summary, set.source.options);
            json->finish();
        }
        strokes.commit();
        if (json) json->commit();
        if (report.seeds == 0) std::cerr << "warning: " << report.noSeeds << "\n";
        if (quiet) return;
        const double segments =
            summary.strokes ? double(summary.points - summary.strokes) / double(summary.strokes)
                            : 0.0;
        char buf[512];
        std::snprintf(buf, sizeof(buf),
                      "%zu strokes (%zu cross-hatches, %zu ridges, %zu valleys) from %zu seeds, "
                      "%zu points, %.1f segments per stroke, %zu bytes -> %s\n"
                      "kernel %s; seconds: load %.3f, hierarchy %.3f, seeding %.3f, trim %.3f, "
                      "field %.3f, tracing %.3f, lines %.3f, write %.3f, total %.3f\n",
                      summary.strokes, summary.crosses, report.lineStats.kept[0],
                      report.lineStats.kept[1], report.seeds, summary.points, segments,
                      summary.bytes, o->output.c_str(), options.kernel.name().c_str(),
                      summary.loadSeconds, report.hierarchySeconds, report.seedingSeconds,
                      report.trimSeconds, report.fieldSeconds, report.tracingSeconds,
                      report.lineSeconds, summary.writeSeconds, summary.totalSeconds);
        std::cerr << buf;
    };
}

}  // namespace vdbhatch::cli
