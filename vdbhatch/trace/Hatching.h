/// @file Hatching.h
/// @brief The converter's pipeline in one call, for `vdb_hatch hatch` and the viewer's
/// run-time re-tracing: statistics hierarchy, seeds for the iso-value, strokes; with the time
/// each stage took and what it produced.
#pragma once

#include <vdbhatch/hierarchy/SeedPlacer.h>
#include <vdbhatch/trace/FeatureLines.h>
#include <vdbhatch/trace/StrokeTracer.h>

#include <functional>
#include <optional>
#include <string>

namespace vdbhatch {

struct HatchOptions {
    KernelSpec kernel;  ///< tracing kernel (defaultKernel(volume) when the caller has none)
    SeedOptions seeds;
    TraceOptions trace;        ///< lengths already in world units (TraceOptions::forGrid)
    FeatureLineOptions lines;  ///< ridge and valley lines added to the strokes (none by default)
};

struct HatchReport {
    KernelSpec kernel;
    std::size_t seeds = 0;
    SeedStats seedStats;
    TraceStats traceStats;
    FeatureLineStats lineStats;
    /// Tone hatching builds the direction field first; tracingSeconds is the rest.
    double hierarchySeconds = 0.0, seedingSeconds = 0.0, fieldSeconds = 0.0, tracingSeconds = 0.0;
    double lineSeconds =
        0.0;  ///< ridges and valleys, the reconstruction they are meshed on included
    /// The statistics hierarchy's build: 1 pass, or 2 where the memory limit left no room
    /// for one's accumulators (StatisticsHierarchy::Passes).
    int hierarchyPasses = 1;
    /// From a volume given up (hatchVolume of a Volume&&): the grid's leaves, those let go
    /// of beyond tracing's reach, and the seconds that took (the surface's band included).
    std::size_t leaves = 0, trimmedLeaves = 0;
    double trimSeconds = 0.0;
    /// Why no seed was placed (whyNoSeeds), where none was; not from a hierarchy built
    /// beforehand, whose caller (the viewer, at every iso change) has the volume to ask.
    std::string noSeeds;
};

/// The stages a progress callback hears about.
enum class HatchStage { Hierarchy, Seeding, Tracing, Lines };
const char* hatchStageName(HatchStage stage);
/// Called with a stage and the fraction of it done (0 at its start, 1 at its end).
using HatchProgress = std::function<void(HatchStage, double)>;

/// Hierarchy, seeds and strokes for @a iso. The source's options field records @a options.
StrokeSet hatchVolume(const Volume& volume, double iso, const HatchOptions& options,
                      HatchReport* report = nullptr, const HatchProgress& progress = {});
/// The same strokes, byte for byte, from a @a volume given up to it: once the seeds are
/// placed it lets go of the grid's leaves that tracing cannot read (trimToTracingReach), so
/// that tracing's peak follows the surface rather than the scan (issue 15). The grid is
/// trimmed in place, and only where a seed was placed: whatever else holds it holds the
/// trimmed grid, good for this surface only.
StrokeSet hatchVolume(Volume&& volume, double iso, const HatchOptions& options,
                      HatchReport* report = nullptr, const HatchProgress& progress = {});

/// Seeds and strokes for @a iso from a hierarchy built beforehand (it does not depend on the
/// iso-value: the viewer builds it once and re-traces from it at every iso change). @a cache,
/// if set, is a reusable field cache kept across calls, as traceStrokes takes it.
StrokeSet hatchVolume(const Volume& volume, const StatisticsHierarchy& hierarchy, double iso,
                      const HatchOptions& options, HatchReport* report = nullptr,
                      const HatchProgress& progress = {}, FieldCache* cache = nullptr);

/// Why hatching @a volume at @a iso found no seed: the iso-value outside the values (the
/// grid's, background included), or a surface that no cell of the hierarchy resolves (smaller
/// than a voxel, or on a plateau; issue 18, row 16).
std::string whyNoSeeds(const Volume& volume, double iso);

/// "tone" or "curvature", as `--hatching` spells them.
const char* hatchingModeName(HatchingMode mode);
/// The mode @a name spells (hatchingModeName's inverse); a usage error for any other name.
HatchingMode parseHatchingMode(const std::string& name);

/// Tone hatching's candidate seeds: a surface cell's chance is 1.5 (voxel / spacing)^2, about
/// one per (spacing / 1.2)^2 of surface, flat parts included; @a seeds gives the user seed and
/// placement tolerances.
SeedOptions candidateOptions(const SeedOptions& seeds, const TraceOptions& trace,
                             const Volume& volume);

/// @a options as a JSON object (what the stroke file's header and the report record), with
/// the traced volume's fingerprint (volumeFingerprint) as "volume_fingerprint" when given.
std::string hatchOptionsJson(const HatchOptions& options, const std::string& fingerprint = {});

/// The kernel a stroke set was traced with, read back from its options; nothing when they
/// do not name one (strokes from elsewhere).
std::optional<KernelSpec> tracedKernel(const StrokeSource& source);

}  // namespace vdbhatch
