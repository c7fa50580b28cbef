// Seeding benchmark: time to place seeds for one iso-value (hierarchy built beforehand), on a
// real CT volume and on one shape in volumes of growing size, fixed and scaled with the volume,
// to show that the cost follows the iso-surface's area and not the volume. Prints JSON.
#include <vdbhatch/hierarchy/SeedPlacer.h>
#include <vdbhatch/io/VolumeFile.h>
#include <vdbhatch/util/Json.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

using namespace vdbhatch;

namespace {

double medianSeedSeconds(const Volume& v, const StatisticsHierarchy& h, double iso, int repeats,
                         std::size_t& seeds, SeedStats& stats) {
    std::vector<double> t;
    for (int r = 0; r < repeats; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
        seeds = placeSeeds(v, h, iso, KernelSpec{KernelType::BSpline, 1.0}, SeedOptions{}, &stats)
                    .size();
        t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    std::sort(t.begin(), t.end());
    return t[t.size() / 2];
}

/// An n^3 volume, every voxel active: an 8-bit sphere of radius @a radius (voxels) with a
/// one-voxel blurred edge on a flat value of 1, so all of the volume is data.
Volume sphereVolume(int n, double radius) {
    DenseVolume d;
    d.dims = {std::size_t(n), std::size_t(n), std::size_t(n)};
    d.values.resize(d.voxelCount());
    const double c = 0.5 * (n - 1);
    for (int k = 0; k < n; ++k)
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                const double r =
                    std::sqrt((i - c) * (i - c) + (j - c) * (j - c) + (k - c) * (k - c));
                d.at(i, j, k) =
                    float(1.0 + std::round(254.0 * 0.5 * std::erfc((r - radius) / std::sqrt(2.0))));
            }
    Volume v;
    v.grid = gridFromDense(d, 0.0f);
    v.polarity = Polarity::Density;
    return v;
}

/// One row of the table: the case, its volume and the median seeding time.
Json report(const char* name, int n, double radius, const Volume& v, double iso, int repeats) {
    const auto dims = v.grid->evalActiveVoxelBoundingBox().dim();
    const StatisticsHierarchy h =
        StatisticsHierarchy::build(v, KernelSpec{KernelType::BSpline, 1.0});
    std::size_t seeds = 0;
    SeedStats stats;
    const double s = medianSeedSeconds(v, h, iso, repeats, seeds, stats);
    Json row;
    row["case"] = name;
    row["n"] = n;
    row["dims"] =
        std::to_string(dims[0]) + "x" + std::to_string(dims[1]) + "x" + std::to_string(dims[2]);
    row["radius"] = jsonNumber(radius);
    row["active_voxels"] = v.grid->activeVoxelCount();
    row["seconds"] = jsonNumber(s);
    row["seeds"] = seeds;
    row["cells_on_surface"] = stats.cellsWithSurface;
    row["regions_visited"] = stats.regionsVisited;
    return row;
}

}  // namespace

int main(int argc, char** argv) {
    std::string engine = "../shared/data/volumes/engine.nrrd";
    int repeats = 5;
    for (int i = 1; i + 1 < argc; i += 2) {
        if (std::string(argv[i]) == "--engine") engine = argv[i + 1];
        if (std::string(argv[i]) == "--repeat") repeats = std::atoi(argv[i + 1]);
    }
    initialize();
    Json rows = Json::array();
    try {
        rows.push_back(report("engine.nrrd, iso 90", 256, 0, loadVolume(engine), 90.0, repeats));
    } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_seeding: skipping engine: %s\n", e.what());
    }
    const std::vector<int> sizes = {64, 128, 256, 512};
    for (int n : sizes)
        rows.push_back(
            report("fixed sphere r = 24", n, 24.0, sphereVolume(n, 24.0), 128.0, repeats));
    for (int n : sizes)
        rows.push_back(
            report("sphere r = n / 3", n, n / 3.0, sphereVolume(n, n / 3.0), 128.0, repeats));
    Json doc;
    doc["seeding"] = rows;
    std::printf("%s\n", doc.dump(1).c_str());
    return 0;
}
