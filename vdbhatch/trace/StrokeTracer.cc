#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/geometry/KernelChoice.h>
#include <vdbhatch/trace/SpacingGrid.h>
#include <vdbhatch/trace/StrokeTracer.h>
#include <vdbhatch/util/Allocator.h>
#include <vdbhatch/util/Memory.h>
#include <vdbhatch/util/Ranks.h>
#include <vdbhatch/util/Stopwatch.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <optional>

namespace vdbhatch {

using openvdb::Coord;
using openvdb::Vec3d;
using openvdb::Vec3f;

TraceOptions TraceOptions::forGrid(const openvdb::FloatGrid& grid) {
    const double voxel = LinearMap(grid.transform()).minVoxelSize();
    TraceOptions o;
    o.tolerance = 0.01 * voxel;
    o.minStep = 0.05 * voxel;
    o.maxStep = 2.0 * voxel;
    o.maxLength = 12.0 * voxel;
    o.minLength = 2.0 * voxel;
    o.frontOffset = 0.03 * voxel;
    o.chordTolerance = 0.02 * voxel;
    o.minAnisotropy = 1.0 / (256.0 * voxel);
    return o;
}

TraceOptions TraceOptions::forVolume(const Volume& volume, HatchingMode hatching) {
    TraceOptions o = forGrid(*volume.grid);
    o.hatching = hatching;
    const LinearMap map(volume.grid->transform());
    const double voxel = map.minVoxelSize();
    const DataTraits traits = analyzeData(volume);
    const bool noisy = traits.quantized || traits.noise > 0.25 * traits.step;
    if (noisy) o.minAnisotropy = 1.0 / (16.0 * voxel);
    o.smoothing = (noisy ? 4.0 : 2.0) * voxel;
    const openvdb::CoordBBox box = volume.grid->evalActiveVoxelBoundingBox();
    const double diagonal =
        box.empty()
            ? 0.0
            : (map.indexToWorld(box.max().asVec3d()) - map.indexToWorld(box.min().asVec3d()))
                  .length();
    o.tone.spacing = std::max(voxel, diagonal / 150.0);
    if (hatching == HatchingMode::Tone) {
        o.maxLength = 12.0 * o.tone.spacing;
        o.minLength = o.tone.spacing;
    }
    return o;
}

const char* stopReasonName(StopReason r) {
    switch (r) {
        case StopReason::Length:
            return "length";
        case StopReason::Turn:
            return "turn";
        case StopReason::NoDirection:
            return "no-direction";
        case StopReason::Lost:
            return "lost";
        case StopReason::Edge:
            return "edge";
        case StopReason::Closed:
            return "closed";
        case StopReason::Steps:
            return "steps";
        case StopReason::Spacing:
            return "spacing";
        case StopReason::Light:
            return "light";
        case StopReason::Count:
            break;
    }
    return "?";
}

std::vector<Seed> thinSeeds(std::vector<Seed> seeds, std::size_t maxSeeds) {
    if (maxSeeds == 0 || seeds.size() <= maxSeeds) return seeds;
    // A hash salted apart from the placement's, which already favoured low values per cell.
    std::vector<std::pair<double, std::size_t>> order(seeds.size());
    for (std::size_t i = 0; i < seeds.size(); ++i) {
        order[i] = {cellHash(seeds[i].cell, 0x7468696eull), i};
    }
    std::nth_element(order.begin(), order.begin() + maxSeeds, order.end());
    order.resize(maxSeeds);
    std::sort(order.begin(), order.end(),
              [](const auto& a, const auto& b) { return a.second < b.second; });
    std::vector<Seed> kept;
    kept.reserve(maxSeeds);
    for (const auto& o : order) kept.push_back(seeds[o.second]);
    return kept;
}

namespace {

/// What keeps a tone stroke of one layer apart from the others and out of the light: the
/// strokes of earlier phases (global) and of its own tile so far (local).
struct LayerGuard {
    const SpacingGrid* global;
    const SpacingGrid* local;
    int layer;
    const ToneOptions* tone;
    Vec3d light;

    /// The separation a stroke of this layer keeps where the normal is @a normal; 0 where
    /// the tone there does not call for the layer.
    double separation(const Vec3d& normal) const {
        const double f = layerDensity(targetTone(normal, light, tone->gamma), layer, *tone);
        return f > 0.0 ? tone->spacing / f : 0.0;
    }
    bool clear(const Vec3d& p, const Vec3d& normal, double radius) const {
        return global->clear(p, normal, radius) && local->clear(p, normal, radius);
    }
    /// Why a stroke must end at @a q, or Count to go on.
    StopReason check(const Vec3d& q, const Vec3d& normal) const {
        const double separation = this->separation(normal);
        if (separation <= 0.0) return StopReason::Light;
        return clear(q, normal, 0.5 * separation) ? StopReason::Count : StopReason::Spacing;
    }
};

/// Samples of @a stroke at most @a gap apart, into @a grid.
void recordStroke(const StrokeSet& set, const Stroke& stroke, double gap, SpacingGrid& grid) {
    const std::uint32_t end = stroke.first + stroke.count;
    for (std::uint32_t i = stroke.first; i < end; ++i) {
        const Vec3d q = set.positions[i], n(set.normals[i]);
        grid.add(q, n);
        if (i + 1 == end) break;
        const Vec3d next = set.positions[i + 1];
        const int pieces = static_cast<int>(std::ceil((next - q).length() / gap));
        for (int k = 1; k < pieces; ++k) grid.add(q + (next - q) * (double(k) / pieces), n);
    }
}

/// One side of a stroke as it grows.
struct Side {
    std::vector<Vec3d> positions;
    std::vector<Vec3f> normals;
    double length = 0.0;
    bool closed = false;

    void clear() {
        positions.clear();
        normals.clear();
        length = 0.0;
        closed = false;
    }
};

/// Whether the surface crosses a face of the active box (0: -x, 1: +x, 2: -y, ...): its outer
/// layer holds values on both sides of the iso. There the data is cut (a scan through the
/// object, a tube's band at the end of its box), and the kernel reaching past the box would
/// close the surface with a cap the data does not hold. Elsewhere the background continues
/// the data, as the air around an object or a level set's far field does, and strokes run to
/// the box: a sphere that touches its box, or a plane whose band is the data's whole depth.
/// Work follows the leaves and tiles on the face, not its area: two objects far apart have a
/// face of billions of voxels, nearly all background.
bool surfaceCrossesFace(const openvdb::FloatGrid& grid, const openvdb::CoordBBox& box, int face,
                        double iso) {
    if (box.empty()) return false;
    const int a = face >> 1;
    openvdb::CoordBBox layer = box;
    layer.min()[a] = layer.max()[a] = (face & 1) ? box.max()[a] : box.min()[a];
    bool above = false, below = false;
    const auto see = [&](double v) {
        above |= v > iso;
        below |= v < iso;
    };
    // The face's area that leaves and tiles cover; what is left shows the background.
    openvdb::Index64 covered = 0;
    for (auto leaf = grid.tree().cbeginLeaf(); leaf && !(above && below); ++leaf) {
        openvdb::CoordBBox part = leaf->getNodeBoundingBox();
        part.intersect(layer);
        if (part.empty()) continue;
        covered += part.volume();
        for (auto p = part.begin(); p; ++p) see(leaf->getValue(*p));
    }
    auto tile = grid.tree().cbeginValueAll();
    tile.setMaxDepth(grid.tree().treeDepth() - 2);  // tiles only, no leaf voxels
    for (; tile && !(above && below); ++tile) {
        openvdb::CoordBBox part;
        tile.getBoundingBox(part);
        part.intersect(layer);
        if (part.empty()) continue;
        covered += part.volume();
        see(*tile);
    }
    if (covered < layer.volume()) see(grid.background());
    return above && below;
}

/// The index box strokes stay in: the active voxels' box grown by the kernel's reach plus a
/// voxel (beyond it the kernel sees background alone), and shrunk by as much inside each
/// face the surface crosses.
IndexBox tracingBox(const Volume& volume, double iso, const KernelSpec& kernel) {
    const openvdb::CoordBBox box = volume.grid->evalActiveVoxelBoundingBox();
    const double margin = kernel.voxelRadius() + 1.0;
    IndexBox out{box.min().asVec3d() - Vec3d(margin), box.max().asVec3d() + Vec3d(margin)};
    for (int face = 0; face < 6; ++face) {
        if (!surfaceCrossesFace(*volume.grid, box, face, iso)) continue;
        const int a = face >> 1;
        if (face & 1)
            out.max[a] = box.max()[a] - margin;
        else
            out.min[a] = box.min()[a] + margin;
    }
    return out;
}

/// Everything one thread needs to trace strokes with field type F.
template <class F>
class Tracer {
public:
    Tracer(F field, const Volume& volume, double iso, const KernelSpec& kernel,
           const TraceOptions& o)
        : mField(std::move(field)),
          mOptions(o),
          mIso(iso),
          mOutside(volume.polarity == Polarity::LevelSet ? 1.0 : -1.0),
          mCosTurn(std::cos(o.maxTurnDegrees * M_PI / 180.0)) {
        const IndexBox box = tracingBox(volume, iso, kernel);
        mIndexMin = box.min;
        mIndexMax = box.max;
        const double l = o.light.length();
        mLight = l > 0.0 ? o.light / l : Vec3d(0, 0, 1);
        mCosCross = std::cos(o.crossAngleDegrees * M_PI / 180.0);
        const Vec3d lo = mField.map().indexToWorld(mIndexMin),
                    hi = mField.map().indexToWorld(mIndexMax);
        mCentre = 0.5 * (lo + hi);
    }

    /// The hatch of @a seed, and its cross-hatch where it faces away from the light, appended
    /// to @a out.
    void traceSeed(const Seed& seed, StrokeSet& out) {
        FieldSample s;
        Vec3d p = seed.position;
        mField.sample(p, Principal::Major, Vec3d(0.0), s);
        ++stats.fieldSamples;
        if (s.lost() || !project(p, s, Principal::Major, Vec3d(0.0)) || !s.hasDirection() ||
            weak(s) || !insideVolume(p)) {
            ++stats.seedsWithout;
            return;
        }
        trace(p, s, Principal::Major, mOptions.maxLength, mOptions.minLength, LineKind::Hatch, out);
        if (mOptions.crossHatch && s.normal.dot(mLight) < mCosCross) {
            FieldSample c;
            mField.sample(p, Principal::Minor, Vec3d(0.0), c);
            ++stats.fieldSamples;
            if (c.hasDirection()) {
                trace(p, c, Principal::Minor, mOptions.crossLength * mOptions.maxLength,
                      mOptions.crossLength * mOptions.minLength, LineKind::Cross, out);
            }
        }
    }

    /// Tone hatching: the strokes candidate @a seed starts, one per layer whose tone it has
    /// and whose strokes (in @a global and @a local, one grid per layer) leave room; each new
    /// stroke's samples go into @a local.
    void traceCandidate(const Seed& seed, const SpacingGrid* global, SpacingGrid* local,
                        StrokeSet& out) {
        FieldSample s;
        Vec3d p = seed.position;
        mField.sample(p, Principal::Major, Vec3d(0.0), s);
        ++stats.fieldSamples;
        if (s.lost() || !project(p, s, Principal::Major, Vec3d(0.0)) || !s.hasDirection() ||
            !insideVolume(p)) {
            ++stats.seedsWithout;
            return;
        }
        bool started = false;
        for (int layer = 0; layer < 2; ++layer) {
            if (layer == 1 && !mOptions.crossHatch) break;
            const LayerGuard guard{&global[layer], &local[layer], layer, &mOptions.tone, mLight};
            const double separation = guard.separation(s.normal);
            if (separation <= 0.0 || !guard.clear(p, s.normal, separation)) continue;
            FieldSample start = s;
            const Principal which = layer == 0 ? Principal::Major : Principal::Minor;
            if (layer == 1) {
                mField.sample(p, which, Vec3d(0.0), start);
                ++stats.fieldSamples;
                if (!start.hasDirection()) continue;
            }
            const double scale = layer == 0 ? 1.0 : mOptions.crossLength;
            const std::size_t before = out.strokes.size();
            trace(p, start, which, scale * mOptions.maxLength, scale * mOptions.minLength,
                  layer == 0 ? LineKind::Hatch : LineKind::Cross, out, &guard);
            if (out.strokes.size() == before) continue;
            started = true;
            recordStroke(out, out.strokes.back(), 0.25 * mOptions.tone.spacing, local[layer]);
        }
        if (!started) ++stats.rejectedSeeds;
    }

    TraceStats stats;

private:
    /// Both sides from the projected seed point @a p with field sample @a s, appended to
    /// @a out as one stroke unless it is shorter than @a minLength; @a guard, for tone
    /// strokes, ends them where others come close or the light is too bright.
    void trace(const Vec3d& p, const FieldSample& s, Principal which, double maxLength,
               double minLength, LineKind kind, StrokeSet& out, const LayerGuard* guard = nullptr) {
        Vec3d forward = s.direction;
        if (mOptions.orientation == StrokeOrientation::Cylindrical) {
            Vec3d ref = Vec3d(0, 0, 1).cross(p - mCentre);
            if (ref.lengthSqr() == 0.0) ref = Vec3d(1, 0, 0);
            if (forward.dot(ref) < 0.0) forward = -forward;
        }
        mAhead.clear();
        mBehind.clear();
        FieldSample start = s;
        start.direction = forward;
        traceSide(p, start, which, 0.5 * maxLength, true, mAhead, guard);
        if (!mAhead.closed) {
            start.direction = -forward;
            traceSide(p, start, which, 0.5 * maxLength, false, mBehind, guard);
        }
        const double length = mAhead.length + mBehind.length;
        if (length < minLength || length <= 0.0) {
            ++stats.tooShort;
            return;
        }
        Stroke stroke;
        stroke.first = static_cast<std::uint32_t>(out.positions.size());
        stroke.count =
            static_cast<std::uint32_t>(mBehind.positions.size() + 1 + mAhead.positions.size());
        stroke.kind = kind;
        stroke.closed = mAhead.closed;
        // Texture coordinate: signed arc length from the seed over the whole length.
        double arc = -mBehind.length;
        Vec3d last = mBehind.positions.empty() ? p : mBehind.positions.back();
        auto add = [&](const Vec3d& q, const openvdb::Vec3f& n) {
            arc += (q - last).length();
            last = q;
            out.positions.push_back(q);
            out.normals.push_back(n);
            out.texcoords.push_back(static_cast<float>(arc / length));
        };
        for (std::size_t i = mBehind.positions.size(); i-- > 0;)
            add(mBehind.positions[i], mBehind.normals[i]);
        add(p, openvdb::Vec3f(s.normal));
        out.texcoords.back() = 0.f;  // the seed, exactly
        for (std::size_t i = 0; i < mAhead.positions.size(); ++i)
            add(mAhead.positions[i], mAhead.normals[i]);
        stroke.cone = coneOfNormals(out.normals.data() + stroke.first, stroke.count);
        out.strokes.push_back(stroke);
    }

    /// Newton steps along the gradient onto the offset surface frontOffset outside the
    /// iso-surface, accepting within a third of it (so at least 2/3 of it outside, which the
    /// chord tolerance leaves room for); @a s is the sample at @a p on
    /// entry and on exit.
    bool project(Vec3d& p, FieldSample& s, Principal which, const Vec3d& reference) {
        const Vec3d start = p;
        for (int it = 0; it < 4; ++it) {
            const double g2 = s.gradient.lengthSqr();
            if (!(g2 > 0.0) || !std::isfinite(g2)) return false;
            const double g = std::sqrt(g2);
            const double miss = s.value - (mIso + mOutside * mOptions.frontOffset * g);
            if (std::abs(miss) <= mOptions.frontOffset * g / 3.0) return true;
            const Vec3d delta = s.gradient * (miss / g2);
            p -= delta;
            if ((p - start).length() > mOptions.maxStep) return false;
            // A small correction (the usual case after an RK step) lands where the linear
            // model says to within its square: take the model's value, keep the sample.
            if (delta.length() <= 4.0 * mOptions.frontOffset) {
                s.value -= miss;
                return true;
            }
            mField.sample(p, which, reference, s);
            ++stats.fieldSamples;
            if (s.lost()) return false;
        }
        return false;
    }

    /// Directions too weakly defined to follow (see TraceOptions::minAnisotropy).
    bool weak(const FieldSample& s) const {
        return s.anisotropy <
               std::max(mOptions.minAnisotropy, mOptions.minRelativeAnisotropy * s.largest);
    }

    bool insideVolume(const Vec3d& p) const {
        const Vec3d x = mField.map().worldToIndex(p);
        for (int a = 0; a < 3; ++a) {
            if (!(x[a] >= mIndexMin[a] && x[a] <= mIndexMax[a])) return false;
        }
        return true;
    }

    void stop(StopReason r) { ++stats.stops[std::size_t(r)]; }

    /// One side: embedded RK4(3) (classical RK4, with the third-order solution from the
    /// first-same-as-last stage: error h/6 |k4 - k5|), every stage's direction signed to agree
    /// with the step's first.
    void traceSide(Vec3d p, FieldSample s, Principal which, double maxLength, bool forward,
                   Side& side, const LayerGuard* guard) {
        const TraceOptions& o = mOptions;
        const Vec3d origin = p, d0 = s.direction;
        Vec3d carried = d0;
        double h = o.maxStep;
        // Both bounds in double: a huge --max-length must not overflow an int.
        constexpr std::size_t kMaxSidePoints = 32000;  // two sides stay under the file's 65535
        const double iterations =
            std::min(8.0 * maxLength / o.minStep, 8.0 * kMaxSidePoints) + 64.0;
        const int maxIterations = static_cast<int>(iterations);
        FieldSample s2, s3, s4, s5;
        bool rejectedLast = false;
        for (int it = 0;; ++it) {
            // What is left is shorter than a step worth taking.
            if (maxLength - side.length < o.minStep) return stop(StopReason::Length);
            if (it == maxIterations || side.positions.size() >= kMaxSidePoints)
                return stop(StopReason::Steps);
            double hMax = std::min(o.maxStep, maxLength - side.length);
            if (std::abs(s.curvature) > 0.0) {
                hMax = std::min(hMax, std::sqrt(8.0 * o.chordTolerance / std::abs(s.curvature)));
            }
            h = std::min(std::max(h, std::min(o.minStep, hMax)), hMax);
            const Vec3d k1 = s.direction;
            mField.sample(p + 0.5 * h * k1, which, k1, s2);
            mField.sample(p + 0.5 * h * s2.direction, which, k1, s3);
            mField.sample(p + h * s3.direction, which, k1, s4);
            const Vec3d y =
                p + (h / 6.0) * (k1 + 2.0 * s2.direction + 2.0 * s3.direction + s4.direction);
            mField.sample(y, which, s4.direction, s5);
            stats.fieldSamples += 4;
            const bool stagesOk = s2.hasDirection() && s3.hasDirection() && s4.hasDirection();
            if (!stagesOk || !s5.hasDirection()) {
                // Walk up to where the direction ends, in smaller steps.
                if (h > 4.0 * o.minStep) {
                    h *= 0.5;
                    ++stats.rejected;
                    rejectedLast = true;
                    continue;
                }
                const FieldSample& bad = !stagesOk ? (!s2.hasDirection()   ? s2
                                                      : !s3.hasDirection() ? s3
                                                                           : s4)
                                                   : s5;
                return stop(bad.lost() ? StopReason::Lost : StopReason::NoDirection);
            }
            const double err = (h / 6.0) * (s4.direction - s5.direction).length();
            if (err > o.tolerance && h > o.minStep * (1.0 + 1e-9)) {
                h = std::max(o.minStep, h * std::max(0.2, 0.9 * std::pow(o.tolerance / err, 0.25)));
                ++stats.rejected;
                rejectedLast = true;
                continue;
            }
            Vec3d q = y;
            if (!project(q, s5, which, s4.direction)) return stop(StopReason::Lost);
            // A coherent field is defined wherever it has a direction; weakness is the
            // curvature field's.
            if (!s5.hasDirection() || (!guard && weak(s5))) {
                return stop(StopReason::NoDirection);
            }
            if (!insideVolume(q)) return stop(StopReason::Edge);
            if (guard) {
                // Tone strokes measure the turn within the surface: the seed's direction
                // carried along, projected into each new tangent plane, so a stroke that
                // wraps a bone or a tube (a geodesic) goes on while one whose field veers
                // stops. Curvature strokes keep the paper's test, against the seed's.
                carried -= s5.normal * carried.dot(s5.normal);
                const double cl = carried.length();
                if (cl > 0.0) carried /= cl;
                if (s5.direction.dot(carried) < mCosTurn) return stop(StopReason::Turn);
                const StopReason why = guard->check(q, s5.normal);
                if (why != StopReason::Count) return stop(why);
            } else if (s5.direction.dot(d0) < mCosTurn) {
                return stop(StopReason::Turn);
            }
            const double step = (q - p).length();
            side.length += step;
            side.positions.push_back(q);
            side.normals.emplace_back(s5.normal);
            ++stats.steps;
            // Back at the seed after going round (a meridian of a torus, a cylinder's circle).
            if (forward && side.length > 4.0 * step && (q - origin).length() < step) {
                side.closed = true;
                return stop(StopReason::Closed);
            }
            p = q;
            s = s5;
            // No growth right after a rejection: the size that just worked is the estimate.
            const double grow = err > 0.0 ? 0.9 * std::pow(o.tolerance / err, 0.25) : 2.0;
            if (!rejectedLast) h = std::min(o.maxStep, h * std::min(2.0, std::max(1.0, grow)));
            rejectedLast = false;
        }
    }

    F mField;
    Side mAhead, mBehind;  // scratch, reused stroke after stroke
    const TraceOptions& mOptions;
    double mIso, mOutside, mCosTurn, mCosCross;
    Vec3d mIndexMin, mIndexMax, mLight, mCentre;
};

/// Seeds are traced in fixed chunks, each into its own arrays, joined in seed order: the
/// result has the same bytes for any thread count or schedule.
constexpr std::size_t kChunk = 256;

/// The most points a trace may make: 32 per seed (over five times the most a shared volume
/// needs with the default options, 5.8 on engine), and at least 65536. Steps of a thousandth of
/// a voxel made 14 million points, 1.8 GB and 85 s on an 85K-voxel torus (issue 18, row 11).
/// Threads stop taking work once it is spent; whether a trace fails does not depend on the
/// schedule, as the count only grows towards the total it is compared with.
class PointBudget {
public:
    explicit PointBudget(std::size_t seeds) : mCap(std::max<std::size_t>(1u << 16, 32 * seeds)) {}
    bool spent() const { return mUsed.load(std::memory_order_relaxed) > mCap; }
    void add(std::size_t points) { mUsed.fetch_add(points, std::memory_order_relaxed); }
    void check() const {
        if (!spent()) return;
        throw usageError("tracing passed " + std::to_string(mCap) +
                         " points (32 per seed): the steps are too fine for this surface; "
                         "raise --min-step, --max-step or --tolerance");
    }

private:
    std::size_t mCap;
    std::atomic<std::size_t> mUsed{0};
};

void addStats(TraceStats& total, const TraceStats& t) {
    total.seedsWithout += t.seedsWithout;
    total.rejectedSeeds += t.rejectedSeeds;
    total.tooShort += t.tooShort;
    total.steps += t.steps;
    total.rejected += t.rejected;
    total.fieldSamples += t.fieldSamples;
    for (std::size_t r = 0; r < total.stops.size(); ++r) total.stops[r] += t.stops[r];
}

/// Appends @a part to @a set (the parts in order), rebasing stroke indices.
void append(StrokeSet& set, const StrokeSet& part) {
    const auto base = static_cast<std::uint32_t>(set.positions.size());
    set.positions.insert(set.positions.end(), part.positions.begin(), part.positions.end());
    set.normals.insert(set.normals.end(), part.normals.begin(), part.normals.end());
    set.texcoords.insert(set.texcoords.end(), part.texcoords.begin(), part.texcoords.end());
    for (Stroke s : part.strokes) {
        s.first += base;
        set.strokes.push_back(s);
    }
}

/// A finished part's arrays at their size: grown by doubling, they held up to twice their
/// points until the join.
void shrink(StrokeSet& part) {
    part.strokes.shrink_to_fit();
    part.positions.shrink_to_fit();
    part.normals.shrink_to_fit();
    part.texcoords.shrink_to_fit();
}

/// Bytes a part's points and strokes take.
template <typename T>
std::size_t bytesOf(const std::vector<T>& v) {
    return v.size() * sizeof(T);
}
std::size_t partBytes(const StrokeSet& p) {
    return bytesOf(p.strokes) + bytesOf(p.positions) + bytesOf(p.normals) + bytesOf(p.texcoords);
}

/// Appends every part to @a set, in order, each released once appended. The set takes its
/// final size first, and what the parts held goes back to the system every 16 MiB: grown as
/// it went beside the parts, the set held up to three times the strokes, a transient that on
/// foot at 1024^3 and 2048^3 passed what a memory limit left the strokes.
void join(std::vector<StrokeSet>& parts, StrokeSet& set) {
    std::size_t points = set.positions.size(), strokes = set.strokes.size();
    for (const StrokeSet& p : parts) {
        points += p.positions.size();
        strokes += p.strokes.size();
    }
    set.positions.reserve(points);
    set.normals.reserve(points);
    set.texcoords.reserve(points);
    set.strokes.reserve(strokes);
    constexpr std::size_t kReleaseEvery = std::size_t(16) << 20;
    std::size_t freed = 0;
    for (StrokeSet& p : parts) {
        append(set, p);
        freed += partBytes(p);
        p = StrokeSet();
        if (freed >= kReleaseEvery) {
            releaseFreedMemory();
            freed = 0;
        }
    }
}

/// With ranks: each traced parts[indices[i]] for i in its rankShare of @a indices; afterwards
/// every rank holds every part, and the budget counts them all.
void gatherParts(Ranks& ranks, const std::vector<std::size_t>& indices,
                 std::vector<StrokeSet>& parts, PointBudget& budget) {
    const auto [first, last] = rankShare(indices.size(), ranks.rank(), ranks.size());
    std::vector<unsigned char> mine;
    ByteWriter out(mine);
    for (std::size_t i = first; i < last; ++i) {
        const StrokeSet& p = parts[indices[i]];
        out.putVector(p.strokes);
        out.putVector(p.positions);
        out.putVector(p.normals);
        out.putVector(p.texcoords);
    }
    gatherFromOthers(ranks, mine, [&](int r, ByteReader& in) {
        const auto [from, to] = rankShare(indices.size(), r, ranks.size());
        for (std::size_t i = from; i < to; ++i) {
            StrokeSet& p = parts[indices[i]];
            in.getVector(p.strokes);
            in.getVector(p.positions);
            in.getVector(p.normals);
            in.getVector(p.texcoords);
            budget.add(p.positions.size());
        }
    });
}

/// With ranks: @a stats summed over every rank's, on every rank.
void sumStats(Ranks& ranks, TraceStats& stats) {
    std::vector<unsigned char> mine;
    ByteWriter(mine).put(stats);
    gatherFromOthers(ranks, mine,
                     [&](int, ByteReader& in) { addStats(stats, in.get<TraceStats>()); });
}

template <class F>
void traceAll(F prototypeField, const Volume& volume, const std::vector<Seed>& seeds, double iso,
              const KernelSpec& kernel, const TraceOptions& options, TraceStats& total,
              const std::function<void(double)>& progress, StrokeSet& set) {
    const std::size_t chunks = (seeds.size() + kChunk - 1) / kChunk;
    std::vector<StrokeSet> parts(chunks);
    const Tracer<F> prototype(std::move(prototypeField), volume, iso, kernel, options);
    tbb::enumerable_thread_specific<Tracer<F>> tracers(prototype);
    std::atomic<std::size_t> done{0};
    std::mutex progressMutex;
    PointBudget budget(seeds.size());
    // With ranks, each traces a contiguous share of the chunks and all gather them.
    Ranks* const ranks = options.ranks;
    const auto share = ownShare(ranks, chunks);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(share.first, share.second),
                      [&](const tbb::blocked_range<std::size_t>& range) {
                          Tracer<F>& t = tracers.local();
                          for (std::size_t c = range.begin(); c != range.end(); ++c) {
                              if (budget.spent()) return;
                              const std::size_t end = std::min(seeds.size(), (c + 1) * kChunk);
                              parts[c].positions.reserve(16 * kChunk);
                              parts[c].normals.reserve(16 * kChunk);
                              parts[c].texcoords.reserve(16 * kChunk);
                              for (std::size_t i = c * kChunk; i < end; ++i)
                                  t.traceSeed(seeds[i], parts[c]);
                              shrink(parts[c]);
                              budget.add(parts[c].positions.size());
                              const std::size_t now = done += end - c * kChunk;
                              if (progress) {
                                  std::unique_lock<std::mutex> lock(progressMutex,
                                                                    std::try_to_lock);
                                  if (lock) progress(double(now) / double(seeds.size()));
                              }
                          }
                      });
    if (ranks) {
        std::vector<std::size_t> all(chunks);
        for (std::size_t c = 0; c < chunks; ++c) all[c] = c;
        gatherParts(*ranks, all, parts, budget);
    }
    budget.check();
    join(parts, set);
    TraceStats traced;
    for (const Tracer<F>& t : tracers) addStats(traced, t.stats);
    if (ranks) sumStats(*ranks, traced);
    addStats(total, traced);
}

/// Tone hatching's schedule: candidates grouped into tiles of space, each tile's traced in
/// its hash order by one thread; tiles in eight phases by the parity of their coordinates,
/// so tiles traced at the same time are a tile apart and see only the strokes of earlier
/// phases (and their own): no result depends on which thread was faster.
void traceTone(FieldCache& cache, const Volume& volume, const std::vector<Seed>& seeds, double iso,
               const KernelSpec& kernel, const TraceOptions& given, TraceStats& total,
               const std::function<void(double)>& progress, StrokeSet& set) {
    if (seeds.empty()) return;
    const double voxel = LinearMap(volume.grid->transform()).minVoxelSize();
    // One spacing for the grids, the tiles and the tracer's guards and samples: at least a
    // voxel, also where a caller left it 0.
    TraceOptions options = given;
    options.tone.spacing = std::max(given.tone.spacing, voxel);
    const double spacing = options.tone.spacing;
    const double widest = spacing / std::max(options.tone.minDensity, 0.05);
    const double tileSize = std::max(32.0 * voxel, options.maxLength + widest);
    struct Keyed {
        Coord tile;
        double order;
        std::uint32_t index;
    };
    std::vector<Keyed> keyed(seeds.size());
    Vec3d lo(std::numeric_limits<double>::max()), hi(-std::numeric_limits<double>::max());
    for (std::size_t i = 0; i < seeds.size(); ++i) {
        const Vec3d& p = seeds[i].position;
        keyed[i] = {Coord(openvdb::Coord::floor(p / tileSize)),
                    cellHash(seeds[i].cell, 0x746f6e65ull), static_cast<std::uint32_t>(i)};
        lo = openvdb::math::minComponent(lo, p);
        hi = openvdb::math::maxComponent(hi, p);
    }
    std::sort(keyed.begin(), keyed.end(), [](const Keyed& a, const Keyed& b) {
        if (a.tile != b.tile) return a.tile < b.tile;
        if (a.order != b.order) return a.order < b.order;
        return a.index < b.index;
    });
    struct Tile {
        Coord key;
        std::size_t begin, end;
    };
    std::vector<Tile> tiles;
    for (std::size_t i = 0; i < keyed.size(); ++i) {
        if (tiles.empty() || tiles.back().key != keyed[i].tile)
            tiles.push_back({keyed[i].tile, i, i});
        tiles.back().end = i + 1;
    }
    // Strokes reach half their length from their seed; a tile's own strokes stay within
    // its box grown by that, and its queries reach the widest separation further.
    const double reach = 0.5 * options.maxLength + voxel;
    const Vec3d margin(reach + widest);
    SpacingGrid global[2] = {SpacingGrid(lo - Vec3d(reach), hi + Vec3d(reach), spacing),
                             SpacingGrid(lo - Vec3d(reach), hi + Vec3d(reach), spacing)};
    struct Worker {
        Tracer<CachedField> tracer;
        SpacingGrid local[2];
    };
    const SpacingGrid tileGrid(Vec3d(0.0), Vec3d(tileSize) + 2.0 * margin, spacing);
    const Worker prototype{Tracer<CachedField>(CachedField(cache), volume, iso, kernel, options),
                           {tileGrid, tileGrid}};
    tbb::enumerable_thread_specific<Worker> workers(prototype);
    std::vector<StrokeSet> parts(tiles.size());
    std::atomic<std::size_t> done{0};
    std::mutex progressMutex;
    PointBudget budget(seeds.size());
    Ranks* const ranks = options.ranks;
    for (int phase = 0; phase < 8; ++phase) {
        std::vector<std::size_t> mine;
        for (std::size_t t = 0; t < tiles.size(); ++t) {
            const Coord& k = tiles[t].key;
            if (((k[0] & 1) | (k[1] & 1) << 1 | (k[2] & 1) << 2) == phase) mine.push_back(t);
        }
        // With ranks, each traces a contiguous share of the phase's tiles (they are in
        // coordinate order: a region of space), and all gather the strokes before the next.
        const auto share = ownShare(ranks, mine.size());
        tbb::parallel_for(tbb::blocked_range<std::size_t>(share.first, share.second, 1),
                          [&](const tbb::blocked_range<std::size_t>& range) {
                              Worker& w = workers.local();
                              for (std::size_t m = range.begin(); m != range.end(); ++m) {
                                  if (budget.spent()) return;
                                  const Tile& tile = tiles[mine[m]];
                                  const Vec3d corner = tile.key.asVec3d() * tileSize - margin;
                                  w.local[0].reset(corner);
                                  w.local[1].reset(corner);
                                  for (std::size_t i = tile.begin; i != tile.end; ++i) {
                                      w.tracer.traceCandidate(seeds[keyed[i].index], global,
                                                              w.local, parts[mine[m]]);
                                  }
                                  shrink(parts[mine[m]]);
                                  budget.add(parts[mine[m]].positions.size());
                                  const std::size_t now = done += tile.end - tile.begin;
                                  if (progress) {
                                      std::unique_lock<std::mutex> lock(progressMutex,
                                                                        std::try_to_lock);
                                      if (lock) progress(double(now) / double(seeds.size()));
                                  }
                              }
                          });
        if (ranks) gatherParts(*ranks, mine, parts, budget);
        budget.check();
        for (std::size_t t : mine) {
            for (const Stroke& s : parts[t].strokes) {
                recordStroke(parts[t], s, 0.25 * spacing,
                             global[s.kind == LineKind::Cross ? 1 : 0]);
            }
        }
    }
    join(parts, set);
    TraceStats traced;
    for (const Worker& w : workers) addStats(traced, w.tracer.stats);
    if (ranks) sumStats(*ranks, traced);
    addStats(total, traced);
}

/// Bytes held for the strokes of each traced seed (its points, normals, texture coordinates
/// and spacing-grid samples, and the seed's copies), and beyond them for everything else a
/// run allocates: measured on the torus and engine (docs/RESULTS.md, "Scale"), with room to
/// spare.
constexpr std::size_t kBytesPerSeed = 256;
constexpr std::size_t kReserve = std::size_t(64) << 20;

/// What @a memoryLimit leaves the field cache (0: no limit) beside what the process holds
/// now (resident memory less @a cacheHeld, the cache's own), the strokes of @a seeds and a
/// reserve, and @a ahead more bytes the run allocates while the cache is in use (the
/// direction field's, bounded from above). Where @a needed of @a ahead (the direction field's
/// expected size) leave less than the cache's minimum, the limit is refused (exit 3, as
/// running out of memory is).
std::size_t cacheLimit(std::size_t memoryLimit, std::size_t seeds, std::size_t cacheHeld,
                       std::size_t ahead, std::size_t needed) {
    if (memoryLimit == 0) return 0;
    // Held, not resident: what the stage before freed (the hierarchy, the direction field's
    // first pass) is given back, and whatever reuses it takes new pages as any allocation
    // does, so the sum below holds. (Crediting its free chunks at half instead, the 18M-voxel
    // torus peaked at 837 MiB under 800M.)
    const std::size_t all = heldBytes();  // the cache's own included
    const std::size_t held = all > cacheHeld ? all - cacheHeld : 0;
    const std::size_t small = seeds * kBytesPerSeed + kReserve;
    if (held + small + needed + FieldCache::kMinimumBytes > memoryLimit) {
        throw memoryLimitError(memoryLimit, "this run", held, "tracing",
                               small + needed + FieldCache::kMinimumBytes);
    }
    const std::size_t base = held + small + ahead;
    if (base + FieldCache::kMinimumBytes > memoryLimit) return FieldCache::kMinimumBytes;
    return memoryLimit - base;
}

/// Of the direction field's bound (every cell of a band block live), the share expected:
/// measured 46% on the torus and 58% on engine.
constexpr double kLiveShare = 0.65;

}  // namespace

StrokeSet traceStrokes(const Volume& volume, std::vector<Seed> allSeeds, double iso,
                       const KernelSpec& kernel, const TraceOptions& options, TraceStats* stats,
                       const std::function<void(double)>& progress, FieldCache* reuse) {
    const bool tone = options.hatching == HatchingMode::Tone;
    // Tone candidates are several per stroke: the cap counts four of them as one seed.
    const std::size_t cap = tone && options.maxSeeds <= std::numeric_limits<std::size_t>::max() / 4
                                ? 4 * options.maxSeeds
                                : options.maxSeeds;
    const std::vector<Seed> seeds = thinSeeds(std::move(allSeeds), cap);
    const CurvatureOptions curvature = CurvatureOptions::forVolume(volume);
    TraceStats total;
    total.seeds = seeds.size();
    StrokeSet set;
    // A cache kept from an earlier call, back to the plain principal directions, or a new one.
    std::optional<FieldCache> own;
    const bool reusable =
        reuse && reuse->reusable() && &reuse->volume() == &volume && reuse->kernel() == kernel;
    if (reusable) reuse->restore();
    // The cache's limit, set again once the direction field's transient memory is freed.
    const auto limitCache = [&](FieldCache* cache, std::size_t ahead, std::size_t needed) {
        const std::size_t limit = cacheLimit(options.memoryLimit, seeds.size(),
                                             cache ? cache->bytes() : 0, ahead, needed);
        if (cache && options.memoryLimit > 0) cache->setByteLimit(limit);
        return limit;
    };
    const auto cacheOfThisCall = [&](std::size_t ahead, std::size_t needed) -> FieldCache& {
        if (reusable) {
            limitCache(reuse, ahead, needed);
            return *reuse;
        }
        return own.emplace(volume, kernel, curvature, limitCache(nullptr, ahead, needed));
    };
    const auto keepCacheStats = [&](const FieldCache& cache) {
        total.cacheBlocks = cache.blockCount();
        total.cacheBytes = cache.bytes();
        total.cacheLimit = cache.byteLimit();
        total.cacheEvictions = cache.evictions();
        total.cacheCompletions = cache.completions();
    };
    if (tone) {
        // The direction field's time: its box and its blocks are part of it.
        const auto fieldStart = std::chrono::steady_clock::now();
        CoherenceOptions coherence;
        coherence.minAnisotropy = options.minAnisotropy;
        coherence.minRelativeAnisotropy = options.minRelativeAnisotropy;
        coherence.smoothing = options.smoothing;
        coherence.light = options.light;
        // The field's data ends where strokes do: a band cut by its box curls there.
        coherence.box = tracingBox(volume, iso, kernel);
        std::vector<Coord> cells(seeds.size());
        for (std::size_t i = 0; i < seeds.size(); ++i) cells[i] = seeds[i].cell;
        const std::vector<Coord> band = blocksAround(cells);
        cells = {};
        // The coherent field lives in the cache: tone hatching always takes the cached field.
        const std::size_t field = coherenceBytes(
            band.size(), coherence, LinearMap(volume.grid->transform()).minVoxelSize());
        FieldCache& cache =
            cacheOfThisCall(field, static_cast<std::size_t>(kLiveShare * double(field)));
        makeCoherent(cache, band, iso, coherence, &total.coherence, options.ranks);
        limitCache(&cache, 0, 0);
        total.fieldSeconds = secondsSince(fieldStart);
        traceTone(cache, volume, seeds, iso, kernel, options, total, progress, set);
        keepCacheStats(cache);
    } else if (options.field == FieldMode::Exact) {
        traceAll(ExactField(volume, kernel, curvature), volume, seeds, iso, kernel, options, total,
                 progress, set);
    } else {
        FieldCache& cache = cacheOfThisCall(0, 0);
        traceAll(CachedField(cache), volume, seeds, iso, kernel, options, total, progress, set);
        keepCacheStats(cache);
    }
    set.source = strokeSourceFor(volume, iso);
    if (stats) *stats = total;
    return set;
}

}  // namespace vdbhatch
