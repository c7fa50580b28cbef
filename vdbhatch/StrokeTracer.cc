#include "StrokeTracer.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>

#include "KernelChoice.h"

namespace vdbhatch {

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

TraceOptions TraceOptions::forVolume(const Volume& volume) {
    TraceOptions o = forGrid(*volume.grid);
    const DataTraits traits = analyzeData(volume);
    if (traits.quantized || traits.noise > 0.25 * traits.step) {
        o.minAnisotropy = 1.0 / (16.0 * LinearMap(volume.grid->transform()).minVoxelSize());
    }
    return o;
}

const char* stopReasonName(StopReason r) {
    switch (r) {
        case StopReason::Length: return "length";
        case StopReason::Turn: return "turn";
        case StopReason::NoDirection: return "no-direction";
        case StopReason::Lost: return "lost";
        case StopReason::Edge: return "edge";
        case StopReason::Closed: return "closed";
        case StopReason::Steps: return "steps";
        case StopReason::Count: break;
    }
    return "?";
}

std::vector<Seed> thinSeeds(const std::vector<Seed>& seeds, std::size_t maxSeeds) {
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

/// One traced stroke before it joins the set.
struct Traced {
    std::vector<Vec3d> positions;
    std::vector<Vec3f> normals;
    std::size_t seedIndex = 0;  ///< where the seed sits in positions
    bool closed = false;
    StrokeKind kind = StrokeKind::Hatch;
};

/// The strokes of one seed.
struct SeedStrokes {
    Traced hatch, cross;
    bool hasHatch = false, hasCross = false;
};

/// One side of a stroke as it grows.
struct Side {
    std::vector<Vec3d> positions;
    std::vector<Vec3f> normals;
    double length = 0.0;
    bool closed = false;
};

/// Everything one thread needs to trace strokes with field type F.
template <class F>
class Tracer {
public:
    Tracer(F field, const Volume& volume, double iso, const KernelSpec& kernel,
           const TraceOptions& o)
        : mField(std::move(field)), mOptions(o), mIso(iso),
          mOutside(volume.polarity == Polarity::LevelSet ? 1.0 : -1.0),
          mCosTurn(std::cos(o.maxTurnDegrees * M_PI / 180.0)) {
        // The volume's edge: where the kernel (and the trilinear cell of the cached field)
        // would reach past the active voxels and see background instead of data.
        const openvdb::CoordBBox box = volume.grid->evalActiveVoxelBoundingBox();
        const double margin = kernel.voxelRadius() + 1.0;
        mIndexMin = box.min().asVec3d() + Vec3d(margin);
        mIndexMax = box.max().asVec3d() - Vec3d(margin);
        const double l = o.light.length();
        mLight = l > 0.0 ? o.light / l : Vec3d(0, 0, 1);
        mCosCross = std::cos(o.crossAngleDegrees * M_PI / 180.0);
        const Vec3d lo = mField.map().indexToWorld(mIndexMin),
                    hi = mField.map().indexToWorld(mIndexMax);
        mCentre = 0.5 * (lo + hi);
    }

    void traceSeed(const Seed& seed, SeedStrokes& out) {
        FieldSample s;
        Vec3d p = seed.position;
        mField.sample(p, Principal::Major, Vec3d(0.0), s);
        ++stats.fieldSamples;
        if (s.lost() || !project(p, s, Principal::Major, Vec3d(0.0)) || !s.hasDirection() ||
            s.anisotropy < mOptions.minAnisotropy || !insideVolume(p)) {
            ++stats.seedsWithout;
            return;
        }
        out.hasHatch = trace(p, s, Principal::Major, mOptions.maxLength, mOptions.minLength,
                             out.hatch);
        out.hatch.kind = StrokeKind::Hatch;
        if (mOptions.crossHatch && s.normal.dot(mLight) < mCosCross) {
            FieldSample c;
            mField.sample(p, Principal::Minor, Vec3d(0.0), c);
            ++stats.fieldSamples;
            if (c.hasDirection()) {
                out.hasCross = trace(p, c, Principal::Minor, mOptions.crossLength * mOptions.maxLength,
                                     mOptions.crossLength * mOptions.minLength, out.cross);
                out.cross.kind = StrokeKind::Cross;
            }
        }
    }

    TraceStats stats;

private:
    /// Both sides from the projected seed point @a p with field sample @a s.
    bool trace(const Vec3d& p, const FieldSample& s, Principal which, double maxLength,
               double minLength, Traced& out) {
        Vec3d forward = s.direction;
        if (mOptions.orientation == StrokeOrientation::Cylindrical) {
            Vec3d ref = Vec3d(0, 0, 1).cross(p - mCentre);
            if (ref.lengthSqr() == 0.0) ref = Vec3d(1, 0, 0);
            if (forward.dot(ref) < 0.0) forward = -forward;
        }
        Side ahead, behind;
        FieldSample start = s;
        start.direction = forward;
        traceSide(p, start, which, 0.5 * maxLength, true, ahead);
        if (!ahead.closed) {
            start.direction = -forward;
            traceSide(p, start, which, 0.5 * maxLength, false, behind);
        }
        const double length = ahead.length + behind.length;
        if (length < minLength || length <= 0.0) {
            ++stats.tooShort;
            return false;
        }
        const std::size_t n = behind.positions.size() + 1 + ahead.positions.size();
        out.positions.reserve(n);
        out.normals.reserve(n);
        for (std::size_t i = behind.positions.size(); i-- > 0;) {
            out.positions.push_back(behind.positions[i]);
            out.normals.push_back(behind.normals[i]);
        }
        out.seedIndex = out.positions.size();
        out.positions.push_back(p);
        out.normals.push_back(Vec3f(s.normal));
        out.positions.insert(out.positions.end(), ahead.positions.begin(), ahead.positions.end());
        out.normals.insert(out.normals.end(), ahead.normals.begin(), ahead.normals.end());
        out.closed = ahead.closed;
        return true;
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
                   Side& side) {
        const TraceOptions& o = mOptions;
        const Vec3d origin = p, d0 = s.direction;
        double h = o.maxStep;
        const int maxIterations = 8 * static_cast<int>(maxLength / o.minStep) + 64;
        FieldSample s2, s3, s4, s5;
        bool rejectedLast = false;
        for (int it = 0;; ++it) {
            // What is left is shorter than a step worth taking.
            if (maxLength - side.length < o.minStep) return stop(StopReason::Length);
            if (it == maxIterations || side.positions.size() >= 60000) return stop(StopReason::Steps);
            double hMax = std::min(o.maxStep, maxLength - side.length);
            if (std::abs(s.curvature) > 0.0) {
                hMax = std::min(hMax, std::sqrt(8.0 * o.chordTolerance / std::abs(s.curvature)));
            }
            h = std::min(std::max(h, std::min(o.minStep, hMax)), hMax);
            const Vec3d k1 = s.direction;
            mField.sample(p + 0.5 * h * k1, which, k1, s2);
            mField.sample(p + 0.5 * h * s2.direction, which, k1, s3);
            mField.sample(p + h * s3.direction, which, k1, s4);
            const Vec3d y = p + (h / 6.0) * (k1 + 2.0 * s2.direction + 2.0 * s3.direction + s4.direction);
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
                const FieldSample& bad = !stagesOk ? (!s2.hasDirection() ? s2 : !s3.hasDirection() ? s3 : s4) : s5;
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
            if (!s5.hasDirection() || s5.anisotropy < o.minAnisotropy) {
                return stop(StopReason::NoDirection);
            }
            if (!insideVolume(q)) return stop(StopReason::Edge);
            if (s5.direction.dot(d0) < mCosTurn) return stop(StopReason::Turn);
            const double step = (q - p).length();
            side.length += step;
            side.positions.push_back(q);
            side.normals.push_back(Vec3f(s5.normal));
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
    const TraceOptions& mOptions;
    double mIso, mOutside, mCosTurn, mCosCross;
    Vec3d mIndexMin, mIndexMax, mLight, mCentre;
};

void addStroke(const Traced& t, StrokeSet& set) {
    Stroke s;
    s.first = static_cast<std::uint32_t>(set.positions.size());
    s.count = static_cast<std::uint32_t>(t.positions.size());
    s.kind = t.kind;
    s.closed = t.closed;
    s.cone = coneOfNormals(t.normals.data(), t.normals.size());
    // Arc length from the seed, over the whole length.
    std::vector<double> arc(t.positions.size(), 0.0);
    for (std::size_t i = 1; i < t.positions.size(); ++i) {
        arc[i] = arc[i - 1] + (t.positions[i] - t.positions[i - 1]).length();
    }
    const double total = arc.empty() ? 0.0 : arc.back();
    const double seedArc = arc[t.seedIndex];
    for (std::size_t i = 0; i < t.positions.size(); ++i) {
        set.texcoords.push_back(total > 0.0 ? static_cast<float>((arc[i] - seedArc) / total) : 0.f);
    }
    set.positions.insert(set.positions.end(), t.positions.begin(), t.positions.end());
    set.normals.insert(set.normals.end(), t.normals.begin(), t.normals.end());
    set.strokes.push_back(s);
}

template <class F>
std::vector<SeedStrokes> traceAll(F prototypeField, const Volume& volume,
                                  const std::vector<Seed>& seeds, double iso,
                                  const KernelSpec& kernel, const TraceOptions& options,
                                  TraceStats& total,
                                  const std::function<void(double)>& progress) {
    std::vector<SeedStrokes> out(seeds.size());
    const Tracer<F> prototype(std::move(prototypeField), volume, iso, kernel, options);
    tbb::enumerable_thread_specific<Tracer<F>> tracers(prototype);
    std::atomic<std::size_t> done{0};
    std::mutex progressMutex;
    const std::size_t grain = 64;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, seeds.size(), grain),
                      [&](const tbb::blocked_range<std::size_t>& range) {
                          Tracer<F>& t = tracers.local();
                          for (std::size_t i = range.begin(); i != range.end(); ++i) {
                              t.traceSeed(seeds[i], out[i]);
                          }
                          const std::size_t now = done += range.size();
                          if (progress) {
                              std::unique_lock<std::mutex> lock(progressMutex, std::try_to_lock);
                              if (lock) progress(double(now) / double(seeds.size()));
                          }
                      });
    for (const Tracer<F>& t : tracers) {
        total.seedsWithout += t.stats.seedsWithout;
        total.tooShort += t.stats.tooShort;
        total.steps += t.stats.steps;
        total.rejected += t.stats.rejected;
        total.fieldSamples += t.stats.fieldSamples;
        for (std::size_t r = 0; r < total.stops.size(); ++r) total.stops[r] += t.stats.stops[r];
    }
    return out;
}

}  // namespace

StrokeSet traceStrokes(const Volume& volume, const std::vector<Seed>& allSeeds, double iso,
                       const KernelSpec& kernel, const TraceOptions& options, TraceStats* stats,
                       const std::function<void(double)>& progress) {
    const std::vector<Seed> seeds = thinSeeds(allSeeds, options.maxSeeds);
    const CurvatureOptions curvature = CurvatureOptions::forGrid(*volume.grid);
    TraceStats total;
    total.seeds = seeds.size();
    std::vector<SeedStrokes> traced;
    if (options.field == FieldMode::Exact) {
        traced = traceAll(ExactField(volume, kernel, curvature), volume, seeds, iso, kernel,
                          options, total, progress);
    } else {
        FieldCache cache(volume, kernel, curvature);
        traced = traceAll(CachedField(cache), volume, seeds, iso, kernel, options, total, progress);
        total.cacheBlocks = cache.blockCount();
        total.cacheBytes = cache.bytes();
    }
    StrokeSet set;
    const openvdb::math::Transform& xf = volume.grid->transform();
    set.source.gridName = volume.name;
    set.source.iso = iso;
    set.source.polarity = volume.polarity;
    set.source.indexToWorld = xf.baseMap()->getAffineMap()->getMat4().transpose();
    set.source.indexBox = volume.grid->evalActiveVoxelBoundingBox();
    for (SeedStrokes& s : traced) {
        if (s.hasHatch) addStroke(s.hatch, set);
        if (s.hasCross) addStroke(s.cross, set);
    }
    if (stats) *stats = total;
    return set;
}

}  // namespace vdbhatch
