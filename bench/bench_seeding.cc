// Seeding benchmark: time to place seeds for one iso-value (hierarchy built beforehand), on a
// real CT volume and on one shape in volumes of growing size, fixed and scaled with the volume,
// to show that the cost follows the iso-surface's area and not the volume. Prints JSON.
#include <vdbhatch/hierarchy/SeedPlacer.h>
#include <vdbhatch/io/VolumeFile.h>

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

void report(const char* name, int n, double radius, const Volume& v, double iso, int repeats,
            bool last) {
    const auto dims = v.grid->evalActiveVoxelBoundingBox().dim();
    const StatisticsHierarchy h =
        StatisticsHierarchy::build(v, KernelSpec{KernelType::BSpline, 1.0});
    std::size_t seeds = 0;
    SeedStats stats;
    const double s = medianSeedSeconds(v, h, iso, repeats, seeds, stats);
    std::printf(
        "  {\"case\": \"%s\", \"n\": %d, \"dims\": \"%dx%dx%d\", \"radius\": %.1f, "
        "\"active_voxels\": %llu, "
        "\"seconds\": %.5f, \"seeds\": %zu, \"cells_on_surface\": %zu, "
        "\"regions_visited\": %zu}%s\n",
        name, n, dims[0], dims[1], dims[2], radius, (unsigned long long)v.grid->activeVoxelCount(),
        s, seeds, stats.cellsWithSurface, stats.regionsVisited, last ? "" : ",");
    std::fflush(stdout);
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
    std::printf("{\"seeding\": [\n");
    try {
        report("engine.nrrd, iso 90", 256, 0, loadVolume(engine), 90.0, repeats, false);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_seeding: skipping engine: %s\n", e.what());
    }
    const std::vector<int> sizes = {64, 128, 256, 512};
    for (int n : sizes)
        report("fixed sphere r = 24", n, 24.0, sphereVolume(n, 24.0), 128.0, repeats, false);
    for (size_t i = 0; i < sizes.size(); ++i) {
        const int n = sizes[i];
        report("sphere r = n / 3", n, n / 3.0, sphereVolume(n, n / 3.0), 128.0, repeats,
               i + 1 == sizes.size());
    }
    std::printf("]}\n");
    return 0;
}
