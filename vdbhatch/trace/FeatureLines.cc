#include <tbb/parallel_for.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/geometry/Curvature.h>
#include <vdbhatch/geometry/MeshRegions.h>
#include <vdbhatch/geometry/SurfaceMesh.h>
#include <vdbhatch/trace/FeatureLines.h>
#include <vdbhatch/util/Stopwatch.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace vdbhatch {

using openvdb::Vec3d;
using openvdb::Vec3f;

namespace {

constexpr float kNone = std::numeric_limits<float>::quiet_NaN();

/// What a mesh vertex brings to the zero sets: k1 (NaN where the vertex takes no part), the
/// change of |k1| along e1 per unit length, and e1, whose sign that change follows.
struct VertexCurvature {
    float k1 = kNone, change = kNone;
    Vec3f e1{0.f};
};

/// k1 and e1 at every mesh vertex, and the change of |k1| along e1 where |k1| is defined and
/// clearly larger than |k2|; outward normals everywhere.
void vertexCurvatures(const SurfaceMesh& mesh, const DerivativeSampler& prototype,
                      Polarity polarity, const CurvatureOptions& curvature,
                      const FeatureLineOptions& options, std::vector<VertexCurvature>& out,
                      std::vector<Vec3f>& normals) {
    out.assign(mesh.points.size(), VertexCurvature{});
    normals.assign(mesh.points.size(), Vec3f(0, 0, 1));
    const double minCurvature = options.minCurvatureVoxels / prototype.map().minVoxelSize();
    forEachPointCurvature(
        mesh, prototype, polarity, curvature, true,
        [&](std::size_t i, const CurvatureSample& c, const Derivatives3& d) {
            if (c.flags & kNoGradient) return;
            normals[i] = Vec3f(c.normal);
            const double a1 = std::abs(c.k1), a2 = std::abs(c.k2);
            if (!c.hasDirections() || a1 - a2 < options.minAnisotropy * a1 || a1 < minCurvature)
                return;
            const double change = std::copysign(1.0, c.k1) * curvatureChangeAlongE1(d, c, polarity);
            out[i] = {float(c.k1), float(change), Vec3f(c.e1)};
        });
}

/// A run of a found curve, on the reconstructed surface, with its length and strength.
struct MeasuredLine {
    MeshCurve curve;
    double length = 0.0, strength = 0.0;
};

/// @a p moved onto the kernel's iso-surface by @a steps Newton steps along the gradient (each
/// at most a voxel): the mesh is the reconstruction's trilinear surface, and two steps put a
/// point on the kernel's own to well under 0.01 voxel. Returns the derivatives there.
Derivatives ontoSurface(DerivativeSampler& sampler, Vec3d& p, double iso, double voxel,
                        int steps = 2) {
    Derivatives d = sampler.atWorld(p);
    for (int step = 0; step < steps; ++step) {
        const double g2 = d.gradient.lengthSqr();
        if (!(g2 > 0.0)) break;
        Vec3d move = (d.value - iso) / g2 * d.gradient;
        if (move.length() > voxel) move *= voxel / move.length();
        p -= move;
        d = sampler.atWorld(p);
    }
    return d;
}

/// The curve's points moved onto the surface, cut into the runs of points where |k1| is
/// prominent (FeatureLineOptions::minProminence), each measured.
std::vector<MeasuredLine> measure(MeshCurve curve, DerivativeSampler& sampler, double iso,
                                  Polarity polarity, const CurvatureOptions& curvature,
                                  double voxel, const FeatureLineOptions& options) {
    const std::size_t n = curve.points.size();
    std::vector<double> k1(n, 0.0);
    std::vector<char> prominent(n, 0);
    const double reach = options.prominenceVoxels * voxel;
    // Prominence changes over voxels, the points are a fraction of one apart: it is measured
    // at every other point (and at the last), and a point between takes it from both
    // neighbours. Each measure costs four samples, a third of the stage on engine.
    std::vector<char> measured(n, 0);
    for (std::size_t i = 0; i < n; ++i) {
        Vec3d& p = curve.points[i];
        const CurvatureSample c =
            principalCurvatures(ontoSurface(sampler, p, iso, voxel), polarity, curvature);
        if (c.flags & kNoGradient) continue;
        curve.normals[i] = Vec3f(c.normal);
        k1[i] = std::abs(c.k1);
        if (!c.hasDirections() || (i % 2 == 1 && i + 1 != n)) continue;
        measured[i] = 1;
        double side = 0.0;
        for (double sign : {-1.0, 1.0}) {
            // The sides need |k1| only roughly: one step from the tangent plane is enough.
            Vec3d q = p + sign * reach * c.e1;
            side =
                std::max(side, std::abs(principalCurvatures(ontoSurface(sampler, q, iso, voxel, 1),
                                                            polarity, curvature)
                                            .k1));
        }
        prominent[i] = side <= (1.0 - options.minProminence) * k1[i] ? 1 : 0;
    }
    for (std::size_t i = 1; i + 1 < n; i += 2) {
        if (!measured[i] && k1[i] > 0.0) prominent[i] = prominent[i - 1] && prominent[i + 1];
    }
    std::vector<MeasuredLine> runs;
    const bool whole = std::all_of(prominent.begin(), prominent.end(), [](char c) { return c; });
    // A closed curve prominent all round stays closed; one with gaps is cut into runs that
    // start after a gap, so that none is split at the curve's arbitrary first point.
    const std::size_t start =
        curve.closed && !whole
            ? std::size_t(std::find(prominent.begin(), prominent.end(), 0) - prominent.begin())
            : 0;
    MeasuredLine run;
    std::size_t previous = 0;
    auto flush = [&] {
        if (run.curve.points.size() >= 2) runs.push_back(std::move(run));
        run = MeasuredLine{};
    };
    for (std::size_t step = 0; step < n; ++step) {
        const std::size_t i = (start + step) % n;
        if (!prominent[i]) {
            flush();
            continue;
        }
        if (!run.curve.points.empty()) {
            const double ds = (curve.points[i] - curve.points[previous]).length();
            run.length += ds;
            run.strength += 0.5 * (k1[i] + k1[previous]) * ds;
        }
        run.curve.points.push_back(curve.points[i]);
        run.curve.normals.push_back(curve.normals[i]);
        previous = i;
    }
    if (whole && curve.closed && run.curve.points.size() > 2) {
        const double ds = (curve.points.front() - curve.points.back()).length();
        run.length += ds;
        run.strength += 0.5 * (k1.front() + k1.back()) * ds;
        run.curve.closed = true;
    }
    flush();
    return runs;
}

}  // namespace

KernelSpec featureLineKernel(const KernelSpec& tracing) {
    switch (tracing.type) {
        case KernelType::BSpline:
        case KernelType::Gaussian:
            return tracing;
        case KernelType::BSplineQI:
        case KernelType::CatmullRom:
        case KernelType::Central:
            break;
    }
    return KernelSpec{KernelType::BSpline, 1.0};
}

StrokeSet traceFeatureLines(const Volume& volume, const openvdb::FloatGrid& surface, double iso,
                            const KernelSpec& tracing, const FeatureLineOptions& options,
                            FeatureLineStats* stats, int regionLog2, std::size_t memoryLimit) {
    const KernelSpec kernel = featureLineKernel(tracing);
    const auto t0 = std::chrono::steady_clock::now();
    StrokeSet set;
    set.source = strokeSourceFor(volume, iso);
    FeatureLineStats st;
    const DerivativeSampler prototype(*volume.grid, kernel);
    const CurvatureOptions curvature = CurvatureOptions::forVolume(volume);
    const double voxel = prototype.map().minVoxelSize();
    const double shortest = options.minLengthVoxels * voxel;

    // Each region's mesh: k1, e1 and the change of |k1| at its points, then the triangles
    // where that change falls through zero along e1. Ridges (k1 > 0) and valleys (k1 < 0) are
    // zero sets of their own, so they never chain into each other.
    const bool wanted[2] = {options.ridges, options.valleys};
    const AddRegionToSets addRegion = [&](const SurfaceMesh& mesh,
                                          std::vector<RegionZeroSet>& zeros) {
        const auto started = std::chrono::steady_clock::now();
        std::vector<VertexCurvature> vc;
        std::vector<Vec3f> normals;
        vertexCurvatures(mesh, prototype, volume.polarity, curvature, options, vc, normals);
        st.meshVertices += mesh.points.size();
        for (const VertexCurvature& v : vc) st.candidates += std::isnan(v.k1) ? 0 : 1;
        st.vertexSeconds += secondsSince(started);
        for (const openvdb::Vec3I& t : mesh.triangles) {
            const VertexCurvature &a = vc[t[0]], &b = vc[t[1]], &c = vc[t[2]];
            if (std::isnan(a.k1) || std::isnan(b.k1) || std::isnan(c.k1)) continue;
            const bool convex = a.k1 > 0.f;
            if ((b.k1 > 0.f) != convex || (c.k1 > 0.f) != convex || !wanted[convex ? 0 : 1])
                continue;
            // e1 has no sign of its own: align the corners to a, and skip triangles around
            // which the alignment does not close (e1 turns by 180 degrees: an umbilic inside).
            const float sb = a.e1.dot(b.e1) >= 0.f ? 1.f : -1.f;
            const float sc = a.e1.dot(c.e1) >= 0.f ? 1.f : -1.f;
            if ((b.e1.dot(c.e1) >= 0.f ? 1.f : -1.f) != sb * sc) continue;
            const float fa = a.change, fb = sb * b.change, fc = sc * c.change;
            if ((fa >= 0.f) == (fb >= 0.f) && (fb >= 0.f) == (fc >= 0.f)) continue;
            // A maximum of |k1| along e1: its change falls from + to - in the direction of e1.
            Vec3d e = Vec3d(a.e1) + double(sb) * Vec3d(b.e1) + double(sc) * Vec3d(c.e1);
            if (!(e.length() > 0.0)) continue;
            e.normalize();
            const double slope =
                derivativeOnTriangle(Vec3d(mesh.points[t[0]]), Vec3d(mesh.points[t[1]]),
                                     Vec3d(mesh.points[t[2]]), fa, fb, fc, e);
            if (!(slope < 0.0)) continue;
            zeros[convex ? 0 : 1].addTriangle(mesh, normals, t[0], t[1], t[2], fa, fb, fc);
        }
    };
    // A curve shorter than the shortest line cannot hold one: most noise crossings are
    // specks, let go as their region is done (measuring costs about five samples a point).
    const RegionZeroSet::Keep longEnough = [shortest](const MeshCurve& c) {
        return curveLength(c) >= shortest;
    };
    std::vector<RegionCurves> found =
        zeroSetsByRegion(MeshRegions(surface, iso, regionLog2), {longEnough, longEnough}, addRegion,
                         nullptr, memoryLimit, "the feature lines");
    st.meshTriangles = found[0].counts.meshFaces;
    st.meshSeconds = secondsSince(t0) - st.vertexSeconds;

    const auto measuring = std::chrono::steady_clock::now();
    const LineKind kinds[2] = {LineKind::Ridge, LineKind::Valley};
    for (int k = 0; k < 2; ++k) {
        st.segments += found[std::size_t(k)].counts.segments;
        std::vector<MeshCurve> curves = std::move(found[std::size_t(k)].curves);
        st.curves += curves.size();
        std::vector<std::vector<MeasuredLine>> lines(curves.size());
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, curves.size(), 16),
                          [&](const auto& range) {
                              DerivativeSampler sampler(prototype);
                              for (std::size_t i = range.begin(); i != range.end(); ++i) {
                                  lines[i] = measure(std::move(curves[i]), sampler, iso,
                                                     volume.polarity, curvature, voxel, options);
                              }
                          });
        for (const std::vector<MeasuredLine>& runs : lines) {
            st.runs += runs.size();
            for (const MeasuredLine& line : runs) {
                if (line.length < shortest || line.strength < options.minStrength) continue;
                appendCurveStrokes(line.curve, kinds[k], set);
                ++st.kept[std::size_t(k)];
            }
        }
    }
    st.measureSeconds = secondsSince(measuring);
    st.seconds = secondsSince(t0);
    if (stats) *stats = st;
    return set;
}

void parseFeatureLines(const std::string& list, FeatureLineOptions& options) {
    bool ridges = false, valleys = false, none = false;
    std::size_t start = 0;
    while (true) {
        const std::size_t end = list.find(',', start);
        const std::string item = list.substr(start, end == std::string::npos ? end : end - start);
        if (item == "ridges" || item == "ridge")
            ridges = true;
        else if (item == "valleys" || item == "valley")
            valleys = true;
        else if (item == "none")
            none = true;
        else
            throw usageError("--lines takes ridges, valleys (comma-separated) or none, not '" +
                             list + "'");
        if (end == std::string::npos) break;
        start = end + 1;
    }
    if (none && (ridges || valleys)) throw usageError("--lines none cannot be given with lines");
    options.ridges = ridges;
    options.valleys = valleys;
}

std::string featureLinesName(const FeatureLineOptions& options) {
    if (options.ridges && options.valleys) return "ridges,valleys";
    if (options.ridges) return "ridges";
    return options.valleys ? "valleys" : "none";
}

void appendCurveStrokes(const MeshCurve& line, LineKind kind, StrokeSet& set) {
    constexpr std::size_t kMaxPoints = 65535;
    const std::size_t n = line.points.size();
    for (std::size_t first = 0; first + 1 < n || (first == 0 && n > 0); first += kMaxPoints - 1) {
        const std::size_t count = std::min(kMaxPoints, n - first);
        if (count < 2) break;
        Stroke s;
        s.first = static_cast<std::uint32_t>(set.positions.size());
        s.count = static_cast<std::uint32_t>(count);
        s.kind = kind;
        s.closed = line.closed && count == n;
        std::vector<double> along(count, 0.0);
        for (std::size_t i = 1; i < count; ++i)
            along[i] =
                along[i - 1] + (line.points[first + i] - line.points[first + i - 1]).length();
        const double total = along.back() > 0.0 ? along.back() : 1.0;
        for (std::size_t i = 0; i < count; ++i) {
            set.positions.push_back(line.points[first + i]);
            set.normals.push_back(line.normals[first + i]);
            set.texcoords.push_back(float(along[i] / total));
        }
        s.cone = coneOfNormals(set.normals.data() + s.first, s.count);
        set.strokes.push_back(s);
        if (count == n) break;
    }
}

void appendStrokes(StrokeSet& set, const StrokeSet& lines) {
    const auto offset = static_cast<std::uint32_t>(set.positions.size());
    for (Stroke s : lines.strokes) {
        s.first += offset;
        set.strokes.push_back(s);
    }
    set.positions.insert(set.positions.end(), lines.positions.begin(), lines.positions.end());
    set.normals.insert(set.normals.end(), lines.normals.begin(), lines.normals.end());
    set.texcoords.insert(set.texcoords.end(), lines.texcoords.begin(), lines.texcoords.end());
}

}  // namespace vdbhatch
