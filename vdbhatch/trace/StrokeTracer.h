/// @file StrokeTracer.h
/// @brief Hatching strokes from seeds (the paper's section 4.2): integrate forward and
/// backward along e1 with an embedded RK4(3) pair and adaptive steps, keep every point just
/// outside the object, stop where the field turns, loses its direction or leaves the volume;
/// cross-hatches along e2 where the surface faces away from the light. TBB over seeds; the
/// result does not depend on the thread count.
#pragma once

#include <vdbhatch/hierarchy/SeedPlacer.h>
#include <vdbhatch/trace/CurvatureField.h>
#include <vdbhatch/trace/DirectionField.h>
#include <vdbhatch/trace/StrokeSet.h>
#include <vdbhatch/trace/Tone.h>
#include <vdbhatch/util/Ranks.h>

#include <array>
#include <functional>
#include <vector>

namespace vdbhatch {

/// How the forward direction of each stroke (the side with positive texture coordinates)
/// is chosen. Either way the tracer keeps it consistent step to step.
enum class StrokeOrientation {
    Seed,         ///< whatever sign the field has at the seed (deterministic)
    Cylindrical,  ///< agree with circles around the volume's world z axis (the paper's field)
};

/// How strokes are laid out.
enum class HatchingMode {
    /// Issue 13, the default: a coherent direction field (DirectionField.h) and evenly spaced
    /// strokes whose density and layers follow the tone under the light (Tone.h).
    Tone,
    /// The paper's: a stroke from every seed along e1, where e1 is well defined, and a
    /// cross-hatch along e2 where the surface faces away from the light.
    Curvature,
};

/// Where the field comes from: exact kernel samples everywhere, or kernel samples at the
/// voxels of the touched blocks, interpolated trilinearly (the default: several times faster,
/// see docs/TRACING.md for the error it adds).
enum class FieldMode { Cached, Exact };

struct TraceOptions {
    /// forVolume() chooses Tone, the pipeline's default; forGrid() and a bare TraceOptions
    /// keep the paper's method, whose voxel-based lengths they set.
    HatchingMode hatching = HatchingMode::Curvature;
    ToneOptions tone;  ///< tone hatching: layers, gamma, spacing
    /// Tone hatching: the direction field's smoothing scale, world units (forVolume: 4 voxels
    /// on quantized or noisy data, 2 otherwise).
    double smoothing = 0.0;
    // Lengths are world units; forGrid() sets them from the voxel size.
    double tolerance = 0.0;  ///< RK4(3) local error bound per step
    double minStep = 0.0;
    double maxStep = 0.0;
    double maxLength = 0.0;    ///< whole stroke, both sides of the seed
    double minLength = 0.0;    ///< shorter strokes are dropped
    double frontOffset = 0.0;  ///< points sit this far outside the surface
    /// Segments are short enough that their chord stays within this of the curved surface
    /// (sagitta h^2 |k| / 8), so the line between two points stays on the front side too.
    double chordTolerance = 0.0;
    /// Curvature hatching: strokes start and go on only where |k1 - k2| is at least this (1 / world
    /// units): where the two principal curvatures differ by less, noise decides the directions
    /// (flat faces of CT data, near-umbilic regions) and strokes there are scribbles.
    double minAnisotropy = 0.0;
    /// ... and at least this fraction of |k1|: near-spheres from meshes and simulations (a
    /// sphere level set made from triangles, an orbital's lobes) have curvature noise of
    /// 10-30% of their curvature, enough to make scribbles of strokes; a torus, a cylinder or
    /// an ellipsoid's flanks differ by far more.
    double minRelativeAnisotropy = 0.2;
    // (Tone hatching takes both as the noise floor of |k1 - k2|: above twice it the field is
    // the principal directions, below it they are filled in; CoherenceOptions.)
    double maxTurnDegrees = 45.0;  ///< stop where the direction turned this far from the seed's
    bool crossHatch = true;
    openvdb::Vec3d light = kDefaultLight;  ///< towards the light (normalised before use)
    double crossAngleDegrees = 70.0;       ///< cross-hatch where angle(normal, light) exceeds this
    double crossLength = 0.6;              ///< cross-hatch length over maxLength
    StrokeOrientation orientation = StrokeOrientation::Seed;
    FieldMode field = FieldMode::Cached;
    /// Trace at most this many seeds (an even, stable subset; 0: all). The default is the
    /// paper's upper count: beyond it a drawing turns grey, and noisy surfaces (skin in CT,
    /// whose speckle has a huge area) would otherwise flood the file.
    std::size_t maxSeeds = 50000;
    /// Bytes the process may hold while tracing (0: no limit): the field cache takes what the
    /// volume, the direction field and a reserve leave, and evicts. Strokes do not depend on
    /// it, so the stroke file's options do not record it. hatchVolume holds the statistics
    /// hierarchy's build to it as well.
    std::size_t memoryLimit = 0;
    /// The processes the run is split over (MPI, issue 15), or none: the direction field's
    /// first pass and the tracing go by region, each rank its share, and every rank ends with
    /// every stroke, the same as one process traces. Not owned.
    Ranks* ranks = nullptr;

    /// Defaults for @a grid: tolerance 0.01 voxel, steps 0.05 to 2 voxels, strokes 2 to 12
    /// voxels, points 0.03 voxel outside (0.02 to 0.04), chords within 0.02 voxel, anisotropy
    /// at least 1 / (256 voxels).
    static TraceOptions forGrid(const openvdb::FloatGrid& grid);
    /// forGrid() with the anisotropy floor raised to 1 / (16 voxels) where the data is
    /// quantized or noisy (analyzeData()): there curvature noise, not shape, sets the
    /// directions on flat and gently curved parts. For tone hatching, lengths follow the
    /// object rather than the voxel: lines at full density lie 1/150 of the volume's diagonal
    /// apart (4 px in a 600 px view that fits it; never under a voxel), strokes reach 12
    /// spacings and are kept from one spacing on.
    static TraceOptions forVolume(const Volume& volume, HatchingMode hatching = HatchingMode::Tone);
};

/// Why strokes ended, per side traced (a stroke has two sides, a closed one one).
/// Spacing and Light end tone strokes only: another stroke of the layer came too close, or
/// the tone fell below what the layer draws.
enum class StopReason {
    Length,
    Turn,
    NoDirection,
    Lost,
    Edge,
    Closed,
    Steps,
    Spacing,
    Light,
    Count
};
const char* stopReasonName(StopReason r);

struct TraceStats {
    std::size_t seeds = 0;         ///< seeds traced (after maxSeeds)
    std::size_t seedsWithout = 0;  ///< seeds with no direction or off the surface
    std::size_t tooShort = 0;      ///< strokes dropped under minLength
    std::size_t steps = 0;         ///< accepted RK steps
    std::size_t rejected = 0;      ///< steps redone with a smaller size
    std::size_t fieldSamples = 0;
    std::size_t cacheBlocks = 0;  ///< 8^3 blocks the cached field computed, again after eviction
    std::size_t cacheBytes = 0;   ///< the most the blocks took
    std::size_t cacheLimit = 0;   ///< what the memory limit left them (0: none)
    std::size_t cacheEvictions = 0;
    std::size_t cacheCompletions = 0;  ///< blocks computed again in full: read past the band
    std::size_t rejectedSeeds = 0;     ///< tone: seeds too close to a stroke, or in the light
    CoherenceStats coherence;          ///< tone: the direction field
    double fieldSeconds = 0.0;         ///< tone: building the direction field (inside tracing)
    std::array<std::size_t, std::size_t(StopReason::Count)> stops{};
};

/// Curvature hatching: traces a hatch from every seed (and a cross-hatch from those facing
/// away from the light), in parallel; strokes come out in seed order, each seed's hatch before
/// its cross-hatch.
/// Tone hatching: the seeds are candidates. The direction field is built over the blocks
/// around them first; then each candidate, in an order fixed by its cell's hash, starts a
/// hatch and a cross-hatch where its tone asks for the layer and no stroke of the layer lies
/// within spacing / density; strokes end where one comes within half that, or where the tone
/// falls below the layer's. Tiles of space are traced in eight phases, tiles of one phase in
/// parallel, so the result is the same for any thread count.
/// @a progress, if set, is called now and then with the fraction of seeds done, from any
/// thread (one call at a time). @a reuse, if set, is a cache of this volume and kernel kept
/// from an earlier call (made reusable, see FieldCache::setReusable): its blocks are used
/// again, and the coherence pass of the earlier call is undone first. The strokes are the
/// same as without it. @a seeds are taken by value: a caller done with them moves them in, and
/// the ones thinning drops are freed before tracing takes its memory (at 2048^3, 4.7 million
/// candidates of 64 bytes beside the 200,000 kept).
StrokeSet traceStrokes(const Volume& volume, std::vector<Seed> seeds, double iso,
                       const KernelSpec& kernel, const TraceOptions& options,
                       TraceStats* stats = nullptr,
                       const std::function<void(double)>& progress = {},
                       FieldCache* reuse = nullptr);

/// The deterministic subset traceStrokes keeps under maxSeeds: the seeds whose cell hashes
/// lowest, back in their original order.
std::vector<Seed> thinSeeds(std::vector<Seed> seeds, std::size_t maxSeeds);

}  // namespace vdbhatch
