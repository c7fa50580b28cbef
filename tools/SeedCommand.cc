#include <vdbhatch/Error.h>
#include <vdbhatch/geometry/KernelChoice.h>
#include <vdbhatch/hierarchy/SeedPlacer.h>
#include <vdbhatch/util/AtomicFile.h>
#include <vdbhatch/util/Stopwatch.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <memory>

#include "Commands.h"
#include "VolumeOptions.h"

namespace vdbhatch::cli {

namespace {

struct SeedCommandOptions {
    VolumeOptions volume;
    KernelOption kernel;
    double iso = NAN;
    std::string output;
    SeedOptions seeds;
    MemoryOption memory;
};

}  // namespace

Runner addSeedCommand(CLI::App& cmd) {
    auto o = std::make_shared<SeedCommandOptions>();
    o->volume.addTo(cmd);
    o->kernel.addTo(cmd,
                    "bspline: placement needs only value and gradient, and the tracer "
                    "re-projects with its own kernel");
    cmd.add_option("--iso", o->iso, "iso-value of the surface to seed")
        ->required()
        ->check(CLI::Number);  // an empty string would read as 0
    cmd.add_option("-o,--output", o->output,
                   "CSV of seeds: x,y,z,nx,ny,nz,i,j,k,probability (default: stdout)");
    cmd.add_option("--density", o->seeds.density,
                   "mean seed probability over the cells the surface passes through (more where "
                   "it is steep and bent)")
        ->capture_default_str();
    cmd.add_option("--min-curvature", o->seeds.minMeanCurvature,
                   "skip regions whose max |mean curvature| x voxel size is below this")
        ->capture_default_str();
    cmd.add_flag("--dense", o->seeds.dense,
                 "a seed in every cell the surface passes through (low-resolution data)");
    cmd.add_option("--seed", o->seeds.userSeed, "user seed of the per-cell hash")
        ->check(CLI::NonNegativeNumber)  // unsigned: -1 would wrap around
        ->capture_default_str();
    o->memory.addTo(cmd,
                    "the statistics hierarchy is built in two passes where one would pass it, "
                    "and refused (exit 3) where both would; the seeds are the same for any limit");
    return [o] {
        if (!std::isfinite(o->iso)) throw usageError("--iso must be a finite number");
        if (!(o->seeds.density >= 0.0) || !std::isfinite(o->seeds.density)) {
            throw usageError("--density must be a non-negative number");
        }
        if (!(o->seeds.minMeanCurvature >= 0.0)) {
            throw usageError("--min-curvature must be a non-negative number");
        }
        o->kernel.parse();  // a bad name fails before any work
        if (!o->output.empty()) checkOutputPath(o->output, o->volume.path);
        const std::size_t memoryLimit = o->memory.bytes();
        const Volume volume = o->volume.load(memoryLimit);
        MemoryOption::checkHeld(memoryLimit, "the volume");
        const KernelSpec kernel = o->kernel.resolve(volume, [](const Volume&) {
            return KernelSpec{KernelType::BSpline, 1.0};
        });
        auto t0 = std::chrono::steady_clock::now();
        const StatisticsHierarchy h =
            StatisticsHierarchy::build(volume, statisticsKernel(volume), memoryLimit);
        const double hierarchySeconds = secondsSince(t0);
        t0 = std::chrono::steady_clock::now();
        SeedStats stats;
        const auto seeds = placeSeeds(volume, h, o->iso, kernel, o->seeds, &stats);
        const double seedSeconds = secondsSince(t0);
        writeOutput(o->output, o->volume.path,
                    [&](std::ostream& out) { writeSeedsCsv(out, seeds); });
        std::cerr << seeds.size() << " seeds for iso " << o->iso << " (kernel " << kernel.name()
                  << "): " << stats.cellsWithSurface << " cells on the surface, "
                  << stats.cellsDrawn << " drawn, " << stats.dropped << " dropped, "
                  << stats.regionsVisited << " regions visited; hierarchy " << hierarchySeconds
                  << " s, seeding " << seedSeconds << " s\n";
    };
}

}  // namespace vdbhatch::cli
