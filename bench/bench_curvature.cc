// Curvature benchmark, our side: writes the analytic scenes (NRRD), near-surface points and
// their exact curvatures for the peers, measures every kernel of ours (error and speed) and
// OpenVDB's CurvatureStencil at voxels, and prints one JSON document. bench/run_curvature.py
// adds Teem's gage and writes docs/RESULTS.md.
#include <openvdb/math/Stencils.h>
#include <tbb/global_control.h>
#include <vdbhatch/geometry/Curvature.h>
#include <vdbhatch/geometry/Probe.h>
#include <vdbhatch/geometry/Shapes.h>
#include <vdbhatch/io/Nrrd.h>
#include <vdbhatch/io/VolumeFile.h>
#include <vdbhatch/util/Json.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

using namespace vdbhatch;
using openvdb::Vec3d;

namespace {

/// A reproducible uniform in [0,1) from a counter (splitmix64), so scenes match across runs.
double uniform(std::uint64_t& state) {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return double((z ^ (z >> 31)) >> 11) * (1.0 / 9007199254740992.0);
}

struct Truth {
    Vec3d p;
    CurvatureSample c;
    bool directional;  ///< e1 well defined: (|k1| - |k2|) >= 5% of |k1|
};

/// Points on the surface (Newton projection from random box points), then moved off it by up
/// to half a voxel along the normal; kept only well inside the box.
std::vector<Truth> nearSurfacePoints(const Shape& shape, int count, std::uint64_t seed) {
    std::vector<Truth> out;
    const double e = shape.halfExtent();
    const double keep = e - 4.0;
    CurvatureOptions exact;
    exact.flatCurvature = 1e-9;
    while (static_cast<int>(out.size()) < count) {
        Vec3d p = shape.center +
                  Vec3d(2 * uniform(seed) - 1, 2 * uniform(seed) - 1, 2 * uniform(seed) - 1) * e;
        bool ok = false;
        for (int it = 0; it < 50; ++it) {
            const Derivatives d = shape.at(p);
            const double g2 = d.gradient.lengthSqr();
            if (g2 < 1e-12) break;
            p -= d.gradient * (d.value / g2);
            if (std::abs(d.value) < 1e-12) {
                ok = true;
                break;
            }
        }
        const Vec3d rel = p - shape.center;
        if (!ok || std::max({std::abs(rel[0]), std::abs(rel[1]), std::abs(rel[2])}) > keep)
            continue;
        const Derivatives d = shape.at(p);
        p += d.gradient.unitSafe() * (uniform(seed) - 0.5);
        Truth t;
        t.p = p;
        t.c = principalCurvatures(shape.at(p), Polarity::LevelSet, exact);
        t.directional = std::abs(t.c.k1) - std::abs(t.c.k2) >= 0.05 * std::abs(t.c.k1);
        out.push_back(t);
    }
    return out;
}

struct Errors {
    double e1Mean = 0, e1P95 = 0, k1Rel = 0, k2Abs = 0;
    int directional = 0;
};

double angleDegrees(const Vec3d& a, const Vec3d& b) {
    const double c = std::min(1.0, std::abs(a.dot(b)) / std::max(1e-300, a.length() * b.length()));
    return std::acos(c) * 180.0 / M_PI;
}

Errors compare(const std::vector<Truth>& truth, const std::vector<ProbeResult>& got) {
    Errors e;
    std::vector<double> angles;
    double k1 = 0, k2 = 0;
    for (size_t i = 0; i < truth.size(); ++i) {
        const CurvatureSample& t = truth[i].c;
        const CurvatureSample& g = got[i].curvature;
        k1 += std::abs(g.k1 - t.k1) / std::abs(t.k1);
        k2 += std::abs(g.k2 - t.k2);
        if (truth[i].directional) angles.push_back(angleDegrees(g.e1, t.e1));
    }
    e.k1Rel = k1 / static_cast<double>(truth.size());
    e.k2Abs = k2 / static_cast<double>(truth.size());
    e.directional = static_cast<int>(angles.size());
    if (!angles.empty()) {
        const double n = static_cast<double>(angles.size());
        double s = 0;
        for (double a : angles) s += a;
        e.e1Mean = s / n;
        std::sort(angles.begin(), angles.end());
        e.e1P95 = angles[std::min(angles.size() - 1, size_t(0.95 * n))];
    }
    return e;
}

double seconds(std::chrono::steady_clock::time_point a) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

/// Probes per second, median of @a repeats runs over @a points with @a threads threads.
double probeRate(const Volume& volume, const KernelSpec& kernel, const std::vector<Vec3d>& points,
                 int threads, int repeats) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    std::vector<double> times;
    std::vector<ProbeResult> results;
    probePoints(volume, kernel, points, results);  // warm-up: memory and caches
    for (int r = 0; r < repeats; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
        probePoints(volume, kernel, points, results);
        times.push_back(seconds(t0));
    }
    return static_cast<double>(points.size()) / median(times);
}

/// OpenVDB's CurvatureStencil at voxel centres within half a voxel of the surface, against
/// the exact principal curvature magnitudes there; ours (bulk, same voxels) beside it.
Json voxelCentreComparison(const Shape& shape, const Volume& volume, const KernelSpec& ours) {
    openvdb::math::CurvatureStencil<openvdb::FloatGrid> stencil(*volume.grid);
    CurvatureOptions exact;
    exact.flatCurvature = 1e-9;
    const CurvatureOptions options = CurvatureOptions::forGrid(*volume.grid);
    DerivativeSampler sampler(*volume.grid, ours);
    double vdbErr = 0, ourErr = 0;
    int n = 0;
    const double voxel = volume.grid->voxelSize()[0];
    const double keep = shape.halfExtent() - 4.0;  // as for the probe points
    for (auto it = volume.grid->cbeginValueOn(); it; ++it) {
        const Vec3d p = volume.grid->indexToWorld(it.getCoord());
        const Vec3d rel = p - shape.center;
        if (std::max({std::abs(rel[0]), std::abs(rel[1]), std::abs(rel[2])}) > keep) continue;
        const Derivatives ex = shape.at(p);
        if (std::abs(ex.value) > 0.5 * voxel) continue;
        const CurvatureSample t = principalCurvatures(ex, Polarity::LevelSet, exact);
        stencil.moveTo(it.getCoord());
        const auto [kmin, kmax] = stencil.principalCurvatures();
        const double ta = std::max(std::abs(t.k1), std::abs(t.k2));
        const double va = std::max(std::abs(double(kmin)), std::abs(double(kmax)));
        const CurvatureSample o = principalCurvatures(
            sampler.atIndex(Vec3d(it.getCoord().asVec3d())), volume.polarity, options);
        vdbErr += std::abs(va - ta) / ta;
        ourErr += std::abs(std::abs(o.k1) - ta) / ta;
        ++n;
    }
    Json j;
    j["voxels"] = n;
    j["openvdb_k1_rel"] = jsonNumber(vdbErr / std::max(n, 1));
    j["ours_k1_rel"] = jsonNumber(ourErr / std::max(n, 1));
    j["ours_kernel"] = ours.name();
    return j;
}

}  // namespace

int main(int argc, char** argv) {
    std::string workdir = "out/bench";
    std::string jsonPath;
    std::string only;        // "SHAPE_FORM:KERNEL" to profile one case
    double halfWidth = 6.0;  // level-set band; room for the widest kernel of the table
    int count = 4000;
    int ratePoints = 200000;
    for (int i = 1; i + 1 < argc; i += 2) {
        const std::string a = argv[i];
        if (a == "--workdir")
            workdir = argv[i + 1];
        else if (a == "--points")
            count = std::atoi(argv[i + 1]);
        else if (a == "--rate-points")
            ratePoints = std::atoi(argv[i + 1]);
        else if (a == "--json")
            jsonPath = argv[i + 1];
        else if (a == "--only")
            only = argv[i + 1];
        else if (a == "--half-width")
            halfWidth = std::atof(argv[i + 1]);
    }
    initialize();
    std::vector<std::string> kernels;
    for (const KernelSpec& k : benchmarkedKernels()) kernels.push_back(k.name());
    struct Scene {
        std::string shape, form;
    };
    std::vector<Scene> scenes;
    for (const char* s : {"torus", "ellipsoid", "sphere", "saddle"}) {
        for (const char* f : {"float", "uint8", "float-band3"}) {
            // The narrow band of common level sets (3 voxels), on the torus only: it decides
            // between the kernels for level sets (docs/CURVATURE.md).
            if (std::string(f) == "float-band3" && std::string(s) != "torus") continue;
            const std::string name = std::string(s) + "_" + f;
            if (only.empty() || only.rfind(name + ":", 0) == 0) scenes.push_back({s, f});
        }
    }
    if (!only.empty()) kernels.assign(1, only.substr(only.find(':') + 1));
    FILE* json = jsonPath.empty() ? stdout : std::fopen(jsonPath.c_str(), "w");
    if (!json) return 1;
    Json sceneRows = Json::array();
    for (size_t si = 0; si < scenes.size(); ++si) {
        const Scene& sc = scenes[si];
        Shape shape = Shape::parse(sc.shape);
        ShapeGridOptions g;
        g.halfWidth = sc.form == "float-band3" ? 3.0 : halfWidth;
        g.margin = 8.0;
        Volume volume;
        if (sc.form != "uint8") {
            volume.grid = makeLevelSet(shape, g);
            volume.polarity = Polarity::LevelSet;
        } else {
            volume.grid = makeDensity8(shape, g);
            volume.polarity = Polarity::Density;
        }
        const std::string base = workdir + "/" + sc.shape + "_" + sc.form;
        writeNrrd(base + ".nrrd", denseFromGrid(*volume.grid), sc.form == "uint8");
        const auto truth = nearSurfacePoints(shape, count, 1234 + si);
        std::vector<Vec3d> points;
        {
            std::ofstream pts(base + ".pts"), tru(base + ".truth.csv");
            pts.precision(17);
            tru.precision(17);
            tru << "x,y,z,k1,k2,e1x,e1y,e1z,directional\n";
            for (const Truth& t : truth) {
                points.push_back(t.p);
                pts << t.p[0] << " " << t.p[1] << " " << t.p[2] << "\n";
                tru << t.p[0] << "," << t.p[1] << "," << t.p[2] << "," << t.c.k1 << "," << t.c.k2
                    << "," << t.c.e1[0] << "," << t.c.e1[1] << "," << t.c.e1[2] << ","
                    << (t.directional ? 1 : 0) << "\n";
            }
        }
        Json row;
        row["shape"] = sc.shape;
        row["form"] = sc.form;
        row["volume"] = base + ".nrrd";
        row["points"] = base + ".pts";
        row["truth"] = base + ".truth.csv";
        const bool timed = sc.shape == "torus" && sc.form != "float-band3";
        std::vector<Vec3d> ratePts;
        if (timed) {
            // The peers time the same, larger list of points: the probe points repeated.
            std::ofstream out(base + ".rate.pts");
            out.precision(17);
            while (static_cast<int>(ratePts.size()) < ratePoints) {
                ratePts.insert(ratePts.end(), points.begin(), points.end());
            }
            ratePts.resize(ratePoints);
            for (const Vec3d& p : ratePts) out << p[0] << " " << p[1] << " " << p[2] << "\n";
        }
        Json kernelRows = Json::array();
        for (const std::string& name : kernels) {
            const KernelSpec kernel = KernelSpec::parse(name);
            const Errors e = compare(truth, probePoints(volume, kernel, points));
            Json k;
            k["kernel"] = kernel.name();
            k["e1_mean_deg"] = jsonNumber(e.e1Mean);
            k["e1_p95_deg"] = jsonNumber(e.e1P95);
            k["k1_rel"] = jsonNumber(e.k1Rel);
            k["k2_abs"] = jsonNumber(e.k2Abs);
            k["directional"] = e.directional;
            if (timed) {
                k["rate_1thread"] = jsonNumber(probeRate(volume, kernel, ratePts, 1, 5));
                k["rate_all"] = jsonNumber(probeRate(volume, kernel, ratePts, 2, 5));
            }
            kernelRows.push_back(k);
        }
        row["kernels"] = kernelRows;
        row["voxel_centres"] = voxelCentreComparison(shape, volume, KernelSpec::parse("bspline"));
        sceneRows.push_back(row);
    }
    Json doc;
    doc["scenes"] = sceneRows;
    std::fprintf(json, "%s\n", doc.dump(1).c_str());
    if (json != stdout) std::fclose(json);
    return 0;
}
