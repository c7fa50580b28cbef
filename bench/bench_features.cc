// Ridge and valley lines on analytic shapes (issue 14): where they lie against where they
// should (an ellipsoid's symmetry planes, a rounded box's fillet mid-lines), how much appears
// on shapes that have none (sphere, cylinder, plane, a noisy sphere), and what it costs.
// Prints one JSON object; bench/run_features.py writes it into docs/RESULTS.md.
//
// usage: bench_features [--repeat N] [--strength S] [--anisotropy A] [--prominence P]
#include <tbb/parallel_for.h>
#include <vdbhatch/geometry/KernelChoice.h>
#include <vdbhatch/geometry/Shapes.h>
#include <vdbhatch/trace/FeatureLines.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <string>
#include <vector>

#include "../tests/trace/FeatureFigures.h"

using namespace vdbhatch;
using Json = nlohmann::ordered_json;

namespace {

struct Scene {
    std::string name;
    Shape shape;
    bool density = false;
    double noise = 0.0;
};

}  // namespace

int main(int argc, char** argv) {
    int repeat = 3;
    FeatureLineOptions options;
    options.ridges = options.valleys = true;
    for (int i = 1; i + 1 < argc; i += 2) {
        const double v = std::atof(argv[i + 1]);
        if (!std::strcmp(argv[i], "--repeat"))
            repeat = std::max(1, int(v));
        else if (!std::strcmp(argv[i], "--strength"))
            options.minStrength = v;
        else if (!std::strcmp(argv[i], "--anisotropy"))
            options.minAnisotropy = v;
        else if (!std::strcmp(argv[i], "--prominence"))
            options.minProminence = v;
    }
    Shape ellipsoid = Shape::parse("ellipsoid"), box = Shape::parse("rounded-box");
    std::vector<Scene> scenes = {
        {"ellipsoid", ellipsoid},
        {"ellipsoid-8bit", ellipsoid, true},
        {"rounded-box", box},
        {"rounded-box-8bit", box, true},
        {"sphere", Shape::parse("sphere")},
        {"sphere-8bit", Shape::parse("sphere"), true},
        {"cylinder", Shape::parse("cylinder")},
        {"cylinder-8bit", Shape::parse("cylinder"), true},
        {"plane", Shape::parse("plane")},
        {"plane-8bit", Shape::parse("plane"), true},
        {"sphere-8bit-noisy", Shape::parse("sphere"), true, 6.0},
    };
    Json out;
    out["options"] = {{"strength", options.minStrength},
                      {"anisotropy", options.minAnisotropy},
                      {"prominence", options.minProminence},
                      {"min_length_voxels", options.minLengthVoxels}};
    Json& rows = out["scenes"] = Json::array();
    for (const Scene& scene : scenes) {
        const Volume v = figures::sceneVolume(scene.shape, scene.density, scene.noise);
        const KernelSpec kernel = defaultKernel(v);
        const double iso = v.polarity == Polarity::LevelSet ? 0.0 : 127.5;
        const openvdb::FloatGrid::Ptr surface = reconstructedGrid(*v.grid, kernel);
        StrokeSet lines;
        FeatureLineStats stats;
        std::vector<double> seconds;
        for (int r = 0; r < repeat; ++r) {
            lines = traceFeatureLines(v, *surface, iso, kernel, options, &stats);
            seconds.push_back(stats.seconds);
        }
        std::sort(seconds.begin(), seconds.end());
        Json row;
        row["scene"] = scene.name;
        row["kernel"] = kernel.name();
        row["mesh_vertices"] = stats.meshVertices;
        row["candidates"] = stats.candidates;
        row["ridges"] = stats.kept[0];
        row["valleys"] = stats.kept[1];
        row["ridge_length"] = figures::lineLength(lines, LineKind::Ridge);
        row["valley_length"] = figures::lineLength(lines, LineKind::Valley);
        row["longest"] = figures::longestLine(lines);
        // Away from the data's edges (4 voxels in from the active box): a plane or a cylinder
        // cut by the box has real creases there.
        row["interior_length"] =
            figures::lineLengthInside(lines, figures::interiorOf(scene.shape, ShapeGridOptions{}));
        row["seconds"] = seconds[seconds.size() / 2];
        if (scene.shape.kind == ShapeKind::Ellipsoid) {
            row["mean_plane_distance"] =
                figures::meanDistanceToSymmetryPlanes(lines, scene.shape.center);
            row["principal_ellipses_length"] = figures::principalEllipsesLength(scene.shape.axes);
        }
        if (scene.shape.kind == ShapeKind::RoundedBox) {
            const figures::EdgeCoverage e = figures::roundedBoxEdges(lines, scene.shape, 1.0, 1.5);
            row["edge_coverage_min"] = *std::min_element(e.coverage.begin(), e.coverage.end());
            row["edge_coverage_mean"] =
                std::accumulate(e.coverage.begin(), e.coverage.end(), 0.0) / 12.0;
            row["edge_mean_distance"] = e.meanDistance;
            row["edges_found"] = std::count_if(e.coverage.begin(), e.coverage.end(),
                                               [](double c) { return c >= 0.5; });
            row["edge_points"] = e.points;
            row["fillet"] = scene.shape.fillet;
        }
        rows.push_back(row);
    }
    {
        // Suggestive contours on the analytic torus seen from 30 degrees above its plane,
        // where its exact curvature says how close to kr = 0 they are.
        const Shape torus = Shape::parse("torus");
        const Volume v = figures::sceneVolume(torus, false);
        const KernelSpec kernel = defaultKernel(v);
        const openvdb::FloatGrid::Ptr surface = reconstructedGrid(*v.grid, kernel);
        const double elevation = 30.0 * M_PI / 180.0, distance = 200.0;
        const openvdb::Vec3d eye =
            torus.center +
            distance * openvdb::Vec3d(0.0, -std::cos(elevation), std::sin(elevation));
        const DerivativeSampler sampler(*v.grid, kernel);
        std::vector<double> seconds;
        std::vector<MeshCurve> curves;
        for (int r = 0; r < repeat; ++r) {
            const auto t0 = std::chrono::steady_clock::now();
            curves = traceSuggestiveContours(*surface, 0.0, Polarity::LevelSet, sampler, eye);
            seconds.push_back(
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        }
        std::sort(seconds.begin(), seconds.end());
        const figures::RadialFit fit = figures::radialFit(curves, torus, eye);
        out["suggestive"] = {{"scene", "torus, elevation 30"},
                             {"kernel", kernel.name()},
                             {"curves", curves.size()},
                             {"points", fit.ratios.size()},
                             {"length", fit.length},
                             {"kr_over_k1_median", fit.quantile(0.5)},
                             {"kr_over_k1_p90", fit.quantile(0.9)},
                             {"kr_over_k1_max", fit.quantile(1.0)},
                             {"min_facing", fit.minFacing},
                             {"seconds", seconds[seconds.size() / 2]}};
    }
    std::cout << out.dump(2) << "\n";
}
