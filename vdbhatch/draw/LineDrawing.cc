#include <tbb/parallel_for.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/draw/Contours.h>
#include <vdbhatch/draw/LineDrawing.h>
#include <vdbhatch/draw/Occlusion.h>
#include <vdbhatch/draw/SuggestiveContours.h>
#include <vdbhatch/geometry/Derivatives.h>
#include <vdbhatch/geometry/KernelChoice.h>
#include <vdbhatch/geometry/MeshRegions.h>
#include <vdbhatch/geometry/SurfaceMesh.h>
#include <vdbhatch/trace/Hatching.h>
#include <vdbhatch/util/Allocator.h>
#include <vdbhatch/util/Memory.h>
#include <vdbhatch/util/Stopwatch.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <stdexcept>

namespace vdbhatch {

namespace {

/// A point of a line being drawn: position, normal and texture coordinate, interpolated
/// together where a line is split.
struct Vertex {
    openvdb::Vec3d p;
    openvdb::Vec3f n;
    float t = 0.f;
};

Vertex lerp(const Vertex& a, const Vertex& b, double s) {
    Vertex v;
    v.p = a.p + s * (b.p - a.p);
    const openvdb::Vec3f n = a.n + float(s) * (b.n - a.n);
    const float l = n.length();
    v.n = l > 0.f ? n / l : a.n;
    v.t = a.t + float(s) * (b.t - a.t);
    return v;
}

/// Where a visibility change between two samples lies: 6 halvings, a 64th of the span.
constexpr int kBisections = 6;

/// The visible runs of a polyline: sampled at its vertices and at least every @a spacing
/// page px between them, each change of visibility located by bisection. A closed line
/// visible throughout comes back as one run with @a wholeLoop set; a closed line whose first
/// and last runs meet at the closing vertex has them joined.
template <typename Visible, typename PageLength>
std::vector<std::vector<Vertex>> visibleRuns(const std::vector<Vertex>& line, bool closed,
                                             double spacing, Visible&& visible,
                                             PageLength&& pageLength, bool& wholeLoop) {
    std::vector<std::vector<Vertex>> runs;
    wholeLoop = false;
    if (line.empty()) return runs;
    const std::size_t n = line.size() + (closed ? 1 : 0);
    auto at = [&](std::size_t i) -> const Vertex& { return line[i % line.size()]; };
    std::vector<Vertex> run;
    Vertex prev = at(0);
    bool prevVisible = visible(prev);
    const bool firstVisible = prevVisible;
    bool changed = false;
    if (prevVisible) run.push_back(prev);
    for (std::size_t i = 1; i < n; ++i) {
        const Vertex& a = at(i - 1);
        const Vertex& b = at(i);
        // Capped: a segment right in front of the eye spans a huge length on the page.
        const double pieces = std::ceil(pageLength(a, b) / spacing);
        const int k = std::isfinite(pieces) ? int(std::clamp(pieces, 1.0, 64.0)) : 64;
        for (int j = 1; j <= k; ++j) {
            const Vertex x = j == k ? b : lerp(a, b, double(j) / k);
            const bool xVisible = visible(x);
            if (xVisible != prevVisible) {
                changed = true;
                Vertex lo = prev, hi = x;  // lo has prev's visibility
                for (int s = 0; s < kBisections; ++s) {
                    const Vertex mid = lerp(lo, hi, 0.5);
                    (visible(mid) == prevVisible ? lo : hi) = mid;
                }
                if (prevVisible) {
                    run.push_back(lo);
                    runs.push_back(std::move(run));
                    run.clear();
                } else {
                    run.push_back(hi);
                }
            }
            if (xVisible && j == k) run.push_back(x);
            prev = x;
            prevVisible = xVisible;
        }
    }
    if (!run.empty()) runs.push_back(std::move(run));
    if (closed && !changed && firstVisible) {
        wholeLoop = true;
        runs.front().pop_back();  // the closing vertex repeats the first
    } else if (closed && firstVisible && prevVisible && runs.size() >= 2) {
        std::vector<Vertex>& last = runs.back();
        last.insert(last.end(), runs.front().begin() + 1, runs.front().end());
        runs.front() = std::move(last);
        runs.pop_back();
    }
    runs.erase(std::remove_if(runs.begin(), runs.end(), [](const auto& r) { return r.size() < 2; }),
               runs.end());
    return runs;
}

double pathLength(const std::vector<openvdb::Vec2d>& page, bool closed) {
    double l = 0.0;
    for (std::size_t i = 1; i < page.size(); ++i) l += (page[i] - page[i - 1]).length();
    if (closed && page.size() > 2) l += (page.front() - page.back()).length();
    return l;
}

/// Keeps the simplified points of @a path (closed paths are simplified as a ring).
void simplifyInPlace(DrawnPath& path, double tolerance) {
    if (path.closed) {
        path.page.push_back(path.page.front());
        path.widths.push_back(path.widths.front());
        path.world.push_back(path.world.front());
    }
    const std::vector<std::size_t> keep = simplifyPath(path.page, path.widths, tolerance);
    DrawnPath out;
    out.closed = path.closed;
    out.grey = path.grey;
    for (std::size_t i : keep) {
        out.page.push_back(path.page[i]);
        out.widths.push_back(path.widths[i]);
        out.world.push_back(path.world[i]);
    }
    if (out.closed) {
        out.page.pop_back();
        out.widths.pop_back();
        out.world.pop_back();
        if (out.page.size() < 3) out.closed = false;
    }
    path = std::move(out);
}

double smoothstep(double e0, double e1, double x) {
    const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
    return t * t * (3.0 - 2.0 * t);
}

/// "NAME at iso V": the title drawings carry (SVG <title>, PDF metadata).
std::string drawingTitle(const std::string& name, double iso) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%.9g", iso);
    return name + " at iso " + buf;
}

/// What every line of the drawing needs: the camera's projection and eye, and an occluder.
struct View {
    glm::dmat4 viewProjection;
    openvdb::Vec3d eye;
    int width, height;

    bool page(const openvdb::Vec3d& p, openvdb::Vec2d& out) const {
        return projectToPage(viewProjection, width, height, p, out);
    }
    /// In front of the eye and on the page or within a few px of it: lines are cut at the
    /// page's edge, so a zoomed-in drawing holds nothing nobody sees.
    bool onPage(const openvdb::Vec3d& p) const {
        constexpr double kMargin = 4.0;
        openvdb::Vec2d q;
        return page(p, q) && q[0] >= -kMargin && q[1] >= -kMargin && q[0] <= width + kMargin &&
               q[1] <= height + kMargin;
    }
    double pageLength(const Vertex& a, const Vertex& b) const { return pageLength(a.p, b.p); }
    double pageLength(const openvdb::Vec3d& a, const openvdb::Vec3d& b) const {
        openvdb::Vec2d pa, pb;
        return page(a, pa) && page(b, pb) ? (pb - pa).length() : 0.0;
    }
    /// @a c's length on the page, a loop's closing segment included (so whichever point it
    /// starts at).
    double pageLength(const MeshCurve& c) const {
        double length = 0.0;
        for (std::size_t i = 1; i < c.points.size(); ++i)
            length += pageLength(c.points[i - 1], c.points[i]);
        if (c.closed && c.points.size() > 2) length += pageLength(c.points.back(), c.points[0]);
        return length;
    }
};

/// What one line gave: its paths and the counts the statistics add up.
struct LinePaths {
    std::vector<DrawnPath> paths;
    std::size_t tested = 0, before = 0;
};

/// A line's paths as bytes for the other ranks, and back.
void writeLinePaths(ByteWriter& w, const LinePaths& l) {
    w.put(l.tested);
    w.put(l.before);
    w.put(l.paths.size());
    for (const DrawnPath& p : l.paths) {
        w.putVector(p.page);
        w.putVector(p.widths);
        w.putVector(p.world);
        w.put(p.closed);
        w.put(p.grey);
    }
}

void readLinePaths(ByteReader& in, LinePaths& l) {
    l.tested = in.get<std::size_t>();
    l.before = in.get<std::size_t>();
    l.paths.resize(in.get<std::size_t>());
    for (DrawnPath& p : l.paths) {
        in.getVector(p.page);
        in.getVector(p.widths);
        in.getVector(p.world);
        p.closed = in.get<bool>();
        p.grey = in.get<float>();
    }
}

/// The visible runs of @a line as simplified page paths; @a widthAt gives a vertex's width and
/// @a greyOf a run's grey. Runs shorter than @a minLength px are dropped.
template <typename Visible, typename WidthAt, typename GreyOf>
void addVisiblePaths(const std::vector<Vertex>& line, bool closed, const View& view,
                     const DrawOptions& o, double minLength, Visible&& visible, WidthAt&& widthAt,
                     GreyOf&& greyOf, LinePaths& out) {
    auto counted = [&](const Vertex& v) {
        ++out.tested;
        return visible(v);
    };
    auto pageLength = [&](const Vertex& a, const Vertex& b) { return view.pageLength(a, b); };
    bool wholeLoop = false;
    for (const std::vector<Vertex>& run :
         visibleRuns(line, closed, o.sampleSpacing, counted, pageLength, wholeLoop)) {
        DrawnPath path;
        path.closed = wholeLoop;
        for (const Vertex& v : run) {
            openvdb::Vec2d q;
            view.page(v.p, q);
            path.page.push_back(q);
            path.widths.push_back(float(widthAt(v)));
            path.world.push_back(v.p);
        }
        if (pathLength(path.page, path.closed) < minLength) continue;
        path.grey = greyOf(run);
        out.before += path.page.size();
        simplifyInPlace(path, o.tolerance);
        out.paths.push_back(std::move(path));
    }
}

/// Calls @a draw(i, occluder, paths) for lines 0 .. count-1 in parallel, with one occluder per
/// task, and returns the paths by line so that joining them in order is deterministic. Under
/// @a ranks each draws a contiguous share of the lines and all gather the rest (collective).
template <typename Draw, typename Report>
std::vector<LinePaths> drawEach(std::size_t count, const Occluder& prototype, Draw&& draw,
                                Report&& report, Ranks* ranks) {
    std::vector<LinePaths> out(count);
    // Named, not bound: the tasks below capture them, which C++17 allows only for variables.
    const std::pair<std::size_t, std::size_t> share = ownShare(ranks, count);
    const std::size_t first = share.first, last = share.second;
    std::atomic<std::size_t> done{0};
    tbb::parallel_for(tbb::blocked_range<std::size_t>(first, last, 16), [&](const auto& range) {
        Occluder occluder(prototype);
        for (std::size_t i = range.begin(); i != range.end(); ++i) draw(i, occluder, out[i]);
        report(double(done += range.size()) / double(last - first));
    });
    if (!ranks || ranks->size() == 1) return out;
    std::vector<unsigned char> mine;
    ByteWriter w(mine);
    for (std::size_t i = first; i < last; ++i) writeLinePaths(w, out[i]);
    gatherFromOthers(*ranks, mine, [&](int r, ByteReader& in) {
        const auto [from, to] = rankShare(count, r, ranks->size());
        for (std::size_t i = from; i < to; ++i) readLinePaths(in, out[i]);
        if (!in.done()) throw std::logic_error("drawEach: a rank sent more lines than its share");
    });
    return out;
}

void append(LinePaths& from, std::vector<DrawnPath>& to, DrawStats& stats) {
    for (DrawnPath& p : from.paths) to.push_back(std::move(p));
    stats.pointsTested += from.tested;
    stats.pointsBeforeSimplify += from.before;
}

}  // namespace

std::size_t Drawing::pathCount() const {
    std::size_t n = 0;
    for (const auto& layer : layers) n += layer.size();
    return n;
}

std::size_t Drawing::pointCount() const {
    std::size_t n = 0;
    for (const auto& layer : layers)
        for (const DrawnPath& p : layer) n += p.page.size();
    return n;
}

bool projectToPage(const glm::dmat4& vp, int width, int height, const openvdb::Vec3d& p,
                   openvdb::Vec2d& page) {
    const glm::dvec4 c = vp * glm::dvec4(p[0], p[1], p[2], 1.0);
    if (!(c.w > 0.0)) return false;
    page = openvdb::Vec2d((0.5 + 0.5 * c.x / c.w) * width, (0.5 - 0.5 * c.y / c.w) * height);
    return true;
}

std::vector<std::size_t> simplifyPath(const std::vector<openvdb::Vec2d>& page,
                                      const std::vector<float>& widths, double tolerance) {
    const std::size_t n = page.size();
    if (n <= 2) {
        std::vector<std::size_t> all(n);
        for (std::size_t i = 0; i < n; ++i) all[i] = i;
        return all;
    }
    auto point = [&](std::size_t i) { return openvdb::Vec3d(page[i][0], page[i][1], widths[i]); };
    std::vector<char> keep(n, 0);
    keep[0] = keep[n - 1] = 1;
    std::vector<std::pair<std::size_t, std::size_t>> stack{{0, n - 1}};
    while (!stack.empty()) {
        const auto [a, b] = stack.back();
        stack.pop_back();
        const openvdb::Vec3d pa = point(a), ab = point(b) - pa;
        const double ll = ab.lengthSqr();
        double worst = -1.0;
        std::size_t at = a;
        for (std::size_t i = a + 1; i < b; ++i) {
            const openvdb::Vec3d ap = point(i) - pa;
            const double s = ll > 0.0 ? std::clamp(ap.dot(ab) / ll, 0.0, 1.0) : 0.0;
            const double d = (ap - s * ab).length();
            if (d > worst) {
                worst = d;
                at = i;
            }
        }
        if (worst > tolerance) {
            keep[at] = 1;
            stack.emplace_back(a, at);
            stack.emplace_back(at, b);
        }
    }
    std::vector<std::size_t> out;
    for (std::size_t i = 0; i < n; ++i)
        if (keep[i]) out.push_back(i);
    return out;
}

namespace {

/// drawStrokes, trimming @a volume's grid to what the surface reads when @a trim is set.
Drawing drawWith(const StrokeSet& strokes, const Volume& volume, bool trim, const Camera& camera,
                 const DrawOptions& o, const DrawProgress& progress) {
    std::mutex progressMutex;  // worker threads report; the callback need not be thread-safe
    auto report = [&](const char* stage, double f) {
        if (!progress) return;
        const std::lock_guard<std::mutex> lock(progressMutex);
        progress(stage, f);
    };
    if (o.width < 1 || o.height < 1 || !(o.sampleSpacing > 0.0) || !(o.tolerance >= 0.0)) {
        throw usageError(
            "drawStrokes: the page must be at least 1x1 px, the sample spacing "
            "positive and the tolerance not negative");
    }
    Drawing drawing;
    drawing.width = o.width;
    drawing.height = o.height;
    const double iso = strokes.source.iso;
    const Polarity polarity = strokes.source.polarity;
    drawing.title =
        drawingTitle(strokes.source.gridName.empty() ? o.volumeName : strokes.source.gridName, iso);
    const glm::dvec3 e = camera.eye();
    const View view{camera.viewProjection(double(o.width) / double(o.height)),
                    openvdb::Vec3d(e.x, e.y, e.z), o.width, o.height};
    drawing.eye = view.eye;
    openvdb::Vec3d light = o.light;
    light.normalize();
    auto t0 = std::chrono::steady_clock::now();
    report("surface", 0.0);
    // Strokes lie on the surface the kernel reconstructs; lines are hidden by that surface,
    // and contours are found on it, not on the raw samples'. Only the leaves it can reach are
    // reconstructed (SurfaceBand): the same answers as a copy of the whole grid, at a share of
    // its memory and time.
    const std::optional<KernelSpec> traced = tracedKernel(strokes.source);
    const KernelSpec kernel = o.kernel ? *o.kernel : traced ? *traced : defaultKernel(volume);
    SurfaceBand band = surfaceBand(*volume.grid, kernel, iso);
    drawing.stats.leaves = band.tiles.size();
    drawing.stats.surfaceLeaves = band.kept;
    // The march box is the whole grid's, as before it was trimmed.
    const openvdb::CoordBBox extent = marchExtent(*volume.grid);
    if (trim) {
        // Nothing after this reads the grid beyond the surface's reach: what lies past it
        // goes back to the system before the surface takes its memory.
        band = trimToSurfaceReach(*volume.grid, kernel, std::move(band));
        drawing.stats.trimmedLeaves = band.trimmed.size();
        releaseFreedMemory();
    }
    checkRoomFor(o.memoryLimit, "the drawing", "the reconstructed surface",
                 reconstructedSurfaceBytes(band));
    const openvdb::FloatGrid::Ptr surface = reconstructedSurface(*volume.grid, kernel, band);
    band = {};
    const RegionRanges ranges(*surface, extent);
    const Occluder prototype(*surface, ranges, iso, polarity);
    drawing.stats.surfaceSeconds = secondsSince(t0);
    // Contour points lie on the surface, their rays graze it: they are tested 0.4 voxel out
    // along the normal, which moves them across the view, not towards the eye. A quarter
    // voxel left engine's contours along its rounded creases dashed; 0.6 let contour points
    // just behind the analytic torus's tube show (TestDrawing). Feature lines lie on the
    // surface too.
    const openvdb::Vec3d voxel = volume.grid->voxelSize();
    const double lift = 0.4 * std::min({voxel[0], voxel[1], voxel[2]});
    // Strokes: visible where they face the eye and nothing lies between.
    t0 = std::chrono::steady_clock::now();
    drawing.stats.strokesIn = strokes.strokes.size();
    std::vector<LinePaths> perStroke = drawEach(
        strokes.strokes.size(), prototype,
        [&](std::size_t si, Occluder& occluder, LinePaths& out) {
            const Stroke& s = strokes.strokes[si];
            if (!o.kinds[lineKindIndex(s.kind)]) return;
            std::vector<Vertex> line(s.count);
            float tmin = 1.f, tmax = -1.f;
            for (std::uint32_t i = 0; i < s.count; ++i) {
                line[i] = {strokes.positions[s.first + i], strokes.normals[s.first + i],
                           strokes.texcoords[s.first + i]};
                tmin = std::min(tmin, line[i].t);
                tmax = std::max(tmax, line[i].t);
            }
            auto lit = [&](const Vertex& v) {
                return std::max(0.0, light.dot(openvdb::Vec3d(v.n)));
            };
            // Hatches ride just outside the surface; feature lines lie on it, and are tested
            // lifted off it as contours are.
            const bool toned = lineKindInfo(s.kind).toned;
            const double raise = toned ? 0.0 : lift;
            auto visible = [&](const Vertex& v) {
                return openvdb::Vec3d(v.n).dot(view.eye - v.p) > 0.0 && view.onPage(v.p) &&
                       !occluder.hidden(v.p + raise * openvdb::Vec3d(v.n), view.eye);
            };
            // Tone by width: thin in light, full in shadow; tapered towards the ends. Feature
            // lines are drawn at one width.
            auto widthAt = [&](const Vertex& v) {
                if (!toned) return o.featureWidth;
                double w = o.lineWidth * (o.lightWidth + (1.0 - o.lightWidth) * (1.0 - lit(v)));
                if (!s.closed && tmax > tmin) {
                    const double along = (v.t - tmin) / (tmax - tmin);
                    w *= 0.15 + 0.85 * smoothstep(0.0, o.taper, std::min(along, 1.0 - along));
                }
                return w;
            };
            auto greyOf = [&](const std::vector<Vertex>& run) {
                if (!o.grey || !toned) return 0.f;
                double sum = 0.0;
                for (const Vertex& v : run) sum += lit(v);
                return float(0.7 * sum / double(run.size()));
            };
            addVisiblePaths(line, s.closed, view, o, 0.5, visible, widthAt, greyOf, out);
        },
        [&](double f) { report("strokes", f); }, o.ranks);
    for (std::size_t si = 0; si < perStroke.size(); ++si) {
        append(perStroke[si], drawing.paths(strokes.strokes[si].kind), drawing.stats);
    }
    drawing.stats.strokeSeconds = secondsSince(t0);

    // Curves found on the surface from the view (contours, suggestive contours): visible where
    // nothing lies between them and the eye, at one width. Returns the seconds it took.
    auto drawCurves = [&](const std::vector<MeshCurve>& lines, LineKind kind, double width,
                          const char* stage) {
        t0 = std::chrono::steady_clock::now();
        std::vector<LinePaths> perLine = drawEach(
            lines.size(), prototype,
            [&](std::size_t li, Occluder& occluder, LinePaths& out) {
                const MeshCurve& c = lines[li];
                if (view.pageLength(c) < o.minContour) return;  // noise loops and specks
                std::vector<Vertex> line(c.points.size());
                for (std::size_t i = 0; i < line.size(); ++i)
                    line[i] = {c.points[i], c.normals[i], 0.f};
                auto visible = [&](const Vertex& v) {
                    return view.onPage(v.p) &&
                           !occluder.hidden(v.p + lift * openvdb::Vec3d(v.n), view.eye);
                };
                addVisiblePaths(
                    line, c.closed, view, o, 1.0, visible, [&](const Vertex&) { return width; },
                    [](const std::vector<Vertex>&) { return 0.f; }, out);
            },
            [&](double f) { report(stage, f); }, o.ranks);
        for (LinePaths& l : perLine) append(l, drawing.paths(kind), drawing.stats);
        return secondsSince(t0);
    };
    const DerivativeSampler curvature(*volume.grid, kernel);
    // Contours and suggestive contours mesh the surface one region at a time, and check the
    // memory limit before each.
    if (o.kinds[lineKindIndex(LineKind::Silhouette)]) {
        t0 = std::chrono::steady_clock::now();
        report("contours", 0.0);
        ContourStats cs;
        const std::vector<ContourLine> lines = traceContours(
            *surface, iso, polarity, curvature, view.eye, &cs, o.ranks, MeshRegions::kDefaultLog2,
            [&](const MeshCurve& c) {
                return view.pageLength(c) >= o.minContour;  // as drawCurves
            },
            o.memoryLimit);
        drawing.stats.contourMeshFaces = cs.meshFaces;
        drawing.stats.contourSegments = cs.segments;
        drawing.stats.contoursIn = lines.size();
        drawing.stats.contourSeconds = secondsSince(t0);
        drawing.stats.silhouetteSeconds =
            drawCurves(lines, LineKind::Silhouette, o.silhouetteWidth, "silhouettes");
    }
    if (o.kinds[lineKindIndex(LineKind::Suggestive)]) {
        t0 = std::chrono::steady_clock::now();
        report("suggestive contours", 0.0);
        const std::vector<MeshCurve> lines =
            traceSuggestiveContours(*surface, iso, polarity, curvature, view.eye, o.suggestive,
                                    nullptr, o.ranks, MeshRegions::kDefaultLog2, o.memoryLimit);
        drawing.stats.suggestiveIn = lines.size();
        drawing.stats.suggestiveSeconds = secondsSince(t0);
        drawing.stats.suggestiveSeconds +=
            drawCurves(lines, LineKind::Suggestive, o.suggestiveWidth, "suggestive");
    }
    drawing.stats.pointsAfterSimplify = drawing.pointCount();
    return drawing;
}

}  // namespace

Drawing drawStrokes(const StrokeSet& strokes, const Volume& volume, const Camera& camera,
                    const DrawOptions& options, const DrawProgress& progress) {
    return drawWith(strokes, volume, false, camera, options, progress);
}

Drawing drawStrokes(const StrokeSet& strokes, Volume&& volume, const Camera& camera,
                    const DrawOptions& options, const DrawProgress& progress) {
    return drawWith(strokes, volume, true, camera, options, progress);
}

}  // namespace vdbhatch
