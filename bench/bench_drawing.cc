// Drawing benchmark: how the occlusion ray march's step trades speed against agreement with
// a fine reference on engine.nrrd's strokes, and how well hidden lines are removed on the
// analytic torus (drawn points on the hidden side, clearly visible points left out). Prints
// JSON for bench/run_drawing.py.
//
// usage: bench_drawing [--engine PATH] [--repeat N]
#include <openvdb/tools/Interpolation.h>
#include <tbb/parallel_for.h>
#include <vdbhatch/draw/LineDrawing.h>
#include <vdbhatch/draw/Occlusion.h>
#include <vdbhatch/geometry/Derivatives.h>
#include <vdbhatch/geometry/KernelChoice.h>
#include <vdbhatch/geometry/Shapes.h>
#include <vdbhatch/io/VolumeFile.h>
#include <vdbhatch/trace/Hatching.h>
#include <vdbhatch/util/Json.h>
#include <vdbhatch/util/Stopwatch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "BenchArgs.h"

using namespace vdbhatch;
using openvdb::Vec3d;

namespace {

StrokeSet hatch(const Volume& volume, double iso, KernelSpec& kernel) {
    HatchOptions h;
    h.kernel = kernel = defaultKernel(volume);
    h.trace = TraceOptions::forVolume(volume);
    return hatchVolume(volume, iso, h);
}

Vec3d eyeOf(const Camera& c) {
    const glm::dvec3 e = c.eye();
    return Vec3d(e.x, e.y, e.z);
}

/// Occlusion of every front-facing stroke point at march step @a step: the answers and the
/// median seconds over @a repeat runs.
std::vector<char> classify(const openvdb::FloatGrid& surface, const RegionRanges& ranges,
                           const StrokeSet& s, const Vec3d& eye, double step, int repeat,
                           double& seconds, std::size_t& rays) {
    std::vector<std::size_t> facing;
    for (std::size_t i = 0; i < s.positions.size(); ++i) {
        if (Vec3d(s.normals[i]).dot(eye - s.positions[i]) > 0.0) facing.push_back(i);
    }
    rays = facing.size();
    std::vector<char> hidden(facing.size());
    std::vector<double> times;
    OcclusionOptions o;
    o.step = step;
    const Occluder prototype(surface, ranges, s.source.iso, s.source.polarity, o);
    for (int r = 0; r < repeat; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, facing.size(), 256),
                          [&](const auto& range) {
                              Occluder occ(prototype);
                              for (std::size_t i = range.begin(); i != range.end(); ++i) {
                                  hidden[i] = occ.hidden(s.positions[facing[i]], eye);
                              }
                          });
        times.push_back(secondsSince(t0));
    }
    std::sort(times.begin(), times.end());
    seconds = times[times.size() / 2];
    return hidden;
}

Json marchTable(const std::string& path, int repeat) {
    initialize();
    const Volume volume = loadVolume(path);
    KernelSpec kernel;
    const StrokeSet s = hatch(volume, 90.0, kernel);
    const Camera camera = aimCamera(*volume.grid, 90.0, CameraRequest::orbit(30.0, 20.0, 1.3));
    const Vec3d eye = eyeOf(camera);
    auto t0 = std::chrono::steady_clock::now();
    const openvdb::FloatGrid::Ptr surface = reconstructedGrid(*volume.grid, kernel);
    const double reconstruct = secondsSince(t0);
    t0 = std::chrono::steady_clock::now();
    const RegionRanges ranges(*surface);
    const double rangeSeconds = secondsSince(t0);
    // Which surface the strokes lie on: front-facing points inside the raw trilinear surface
    // against inside the kernel's reconstruction.
    std::size_t facing = 0, insideRaw = 0, insideSurface = 0;
    {
        const float sign = s.source.polarity == Polarity::Density ? 1.f : -1.f;
        auto raw = volume.grid->getConstAccessor();
        auto rec = surface->getConstAccessor();
        for (std::size_t i = 0; i < s.positions.size(); ++i) {
            if (Vec3d(s.normals[i]).dot(eye - s.positions[i]) <= 0.0) continue;
            ++facing;
            const Vec3d ijk = volume.grid->worldToIndex(s.positions[i]);
            insideRaw += sign * (openvdb::tools::BoxSampler::sample(raw, ijk) - 90.f) > 0.f;
            insideSurface += sign * (openvdb::tools::BoxSampler::sample(rec, ijk) - 90.f) > 0.f;
        }
    }
    double refSeconds = 0.0;
    std::size_t rays = 0;
    const double referenceStep = 0.0625;
    const std::vector<char> ref =
        classify(*surface, ranges, s, eye, referenceStep, 1, refSeconds, rays);
    Json march = Json::array();
    for (double step : {0.25, 0.5, 1.0, 2.0}) {
        double seconds = 0.0;
        const std::vector<char> h = classify(*surface, ranges, s, eye, step, repeat, seconds, rays);
        std::size_t differ = 0, hiddenCount = 0;
        for (std::size_t i = 0; i < h.size(); ++i) {
            differ += h[i] != ref[i];
            hiddenCount += h[i];
        }
        Json row;
        row["step"] = jsonNumber(step);
        row["seconds"] = jsonNumber(seconds);
        row["rays_per_second"] = jsonNumber(double(rays) / seconds);
        row["hidden"] = hiddenCount;
        row["disagree"] = differ;
        row["disagree_fraction"] = jsonNumber(double(differ) / double(rays));
        march.push_back(row);
    }
    Json j;
    j["strokes"] = s.strokes.size();
    j["points"] = s.positions.size();
    j["rays"] = rays;
    j["reconstruct_seconds"] = jsonNumber(reconstruct);
    j["range_seconds"] = jsonNumber(rangeSeconds);
    j["stored_regions"] = ranges.storedRegions();
    j["facing"] = facing;
    j["inside_raw"] = insideRaw;
    j["inside_reconstructed"] = insideSurface;
    j["reference_step"] = jsonNumber(referenceStep);
    j["march"] = march;
    return j;
}

Json torusAccuracy() {
    Shape shape = Shape::parse("torus");
    ShapeGridOptions g;
    g.halfWidth = 5.0;
    const Volume volume{makeLevelSet(shape, g), "torus", Polarity::LevelSet};
    KernelSpec kernel;
    const StrokeSet s = hatch(volume, 0.0, kernel);
    Json rows = Json::array();
    for (double elevation : {15.0, 35.0, 60.0}) {
        const Camera camera = aimCamera(*volume.grid, 0.0, CameraRequest::orbit(30.0, elevation));
        const Vec3d eye = eyeOf(camera);
        DrawOptions o;
        o.kernel = kernel;
        o.tolerance = 1e-9;
        const auto t0 = std::chrono::steady_clock::now();
        const Drawing d = drawStrokes(s, volume, camera, o);
        const double seconds = secondsSince(t0);
        auto deepest = [&](const Vec3d& p, double skip) {
            const Vec3d dir = eye - p;
            const double l = dir.length();
            double lowest = 1e30;
            for (double t = skip; t < l; t += 0.25)
                lowest = std::min(lowest, shape.at(p + dir * (t / l)).value);
            return lowest;
        };
        auto nv = [&](const Vec3d& p) {
            Vec3d n = shape.at(p).gradient;
            return (n / n.length()).dot((eye - p) / (eye - p).length());
        };
        std::size_t drawn = 0, behind = 0, away = 0, clear = 0, missed = 0, silhouettePoints = 0;
        double worstContour = 0.0;
        std::set<std::tuple<double, double, double>> seen;
        for (const auto* group : {&d.paths(LineKind::Hatch), &d.paths(LineKind::Cross)}) {
            for (const DrawnPath& p : *group) {
                for (const Vec3d& x : p.world) {
                    ++drawn;
                    seen.insert({x[0], x[1], x[2]});
                    behind += deepest(x, 1.5) < -0.25;
                    away += nv(x) < -0.05;
                }
            }
        }
        for (const DrawnPath& p : d.paths(LineKind::Silhouette)) {
            for (const Vec3d& x : p.world) {
                ++silhouettePoints;
                worstContour = std::max(worstContour, std::abs(nv(x)));
            }
        }
        for (const Vec3d& x : s.positions) {
            if (nv(x) < 0.2 || deepest(x, 1.5) < 0.5) continue;
            ++clear;
            missed += !seen.count({x[0], x[1], x[2]});
        }
        Json row;
        row["elevation"] = jsonNumber(elevation);
        row["stroke_points"] = s.positions.size();
        row["drawn"] = drawn;
        row["drawn_behind"] = behind;
        row["drawn_facing_away"] = away;
        row["clear"] = clear;
        row["missed"] = missed;
        row["silhouette_points"] = silhouettePoints;
        row["worst_contour_nv"] = jsonNumber(worstContour);
        row["seconds"] = jsonNumber(seconds);
        rows.push_back(row);
    }
    return rows;
}

}  // namespace

int main(int argc, char** argv) {
    const bench::BenchArgs args = bench::parseBenchArgs(argc, argv);
    const std::string& engine = args.engine;
    const int repeat = args.repeat;
    Json doc;
    doc["torus"] = torusAccuracy();
    if (!engine.empty()) doc["engine"] = marchTable(engine, repeat);
    std::printf("%s\n", doc.dump(1).c_str());
    return 0;
}
