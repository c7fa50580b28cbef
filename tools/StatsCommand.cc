#include <vdbhatch/Error.h>
#include <vdbhatch/geometry/KernelChoice.h>
#include <vdbhatch/hierarchy/StatisticsHierarchy.h>
#include <vdbhatch/util/Json.h>
#include <vdbhatch/util/Memory.h>

#include <chrono>
#include <cstdio>
#include <memory>

#include "Commands.h"
#include "VolumeOptions.h"

namespace vdbhatch::cli {

namespace {

struct StatsOptions {
    VolumeOptions volume;
    KernelOption kernel;
    MemoryOption memory;
    bool json = false;
};

}  // namespace

Runner addStatsCommand(CLI::App& cmd) {
    auto o = std::make_shared<StatsOptions>();
    o->volume.addTo(cmd);
    o->kernel.addTo(cmd, "chosen from the data, Gaussians capped at sigma 1");
    o->memory.addTo(cmd,
                    "a limit the volume and the hierarchy would pass is refused (exit 3) before "
                    "the build, and the statistics are the same for any limit");
    cmd.add_flag("--json", o->json, "print the statistics as JSON");
    cmd.footer(
        "Level l holds one region per 2^l x 2^l x 2^l cells: min/max value, max |gradient| and\n"
        "max |mean curvature| over its voxels, each quantized to 8 bits conservatively (bounds\n"
        "never tighter than the data; the step is the range / 255).");
    return [o] {
        o->kernel.parse();  // a bad name or size fails before any work
        const std::size_t memoryLimit = o->memory.bytes();
        const Volume volume = o->volume.load(memoryLimit);
        MemoryOption::checkHeld(memoryLimit, "the volume");
        const KernelSpec kernel = o->kernel.resolve(volume, statisticsKernel);
        const auto t0 = std::chrono::steady_clock::now();
        const StatisticsHierarchy h = StatisticsHierarchy::build(volume, kernel, memoryLimit);
        const double seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const auto& v = h.valueQuantizer();
        const auto& g = h.gradientQuantizer();
        const auto& k = h.curvatureQuantizer();
        const double volumeBytes = double(volume.grid->tree().memUsage());
        if (o->json) {
            Json j;
            j["volume"] = o->volume.path;
            j["kernel"] = kernel.name();
            j["build_seconds"] = seconds;
            j["memory_bytes"] = h.memoryBytes();
            j["volume_memory_bytes"] = volume.grid->tree().memUsage();
            j["memory_limit"] = memoryLimit;
            j["hierarchy_passes"] = h.passCount();
            j["peak_bytes"] = peakResidentBytes();
            j["value_range"] = {jsonNumber(v.decode(0)), jsonNumber(v.decode(255))};
            j["value_step"] = jsonNumber(v.step);
            j["max_gradient"] = jsonNumber(g.decode(255));
            j["gradient_step"] = jsonNumber(g.step);
            j["max_mean_curvature"] = jsonNumber(k.decode(255));
            j["curvature_step"] = jsonNumber(k.step);
            Json& levels = j["levels"] = Json::array();
            for (int l = 1; l <= h.levelCount(); ++l) {
                levels.push_back({{"level", l},
                                  {"cells_per_region", 1 << l},
                                  {"regions", h.level(l).activeVoxelCount()},
                                  {"memory_bytes", h.level(l).tree().memUsage()}});
            }
            std::printf("%s\n", j.dump().c_str());
            return;
        }
        std::printf("%s: statistics hierarchy with kernel %s, built in %.3f s\n",
                    o->volume.path.c_str(), kernel.name().c_str(), seconds);
        std::printf("  value range %g .. %g (step %g)\n", v.decode(0), v.decode(255), v.step);
        std::printf("  max |gradient| %g (step %g), max |mean curvature| %g (step %g)\n",
                    g.decode(255), g.step, k.decode(255), k.step);
        const double hierarchyBytes = static_cast<double>(h.memoryBytes());
        std::printf("  memory %.2f MiB (%.1f%% of the volume's %.2f MiB)\n",
                    hierarchyBytes / 1048576.0, 100.0 * hierarchyBytes / volumeBytes,
                    volumeBytes / 1048576.0);
        std::printf("  level  cells/region  regions     memory\n");
        for (int l = 1; l <= h.levelCount(); ++l) {
            std::printf("  %5d  %12d  %9llu  %7.2f MiB\n", l, 1 << l,
                        (unsigned long long)h.level(l).activeVoxelCount(),
                        static_cast<double>(h.level(l).tree().memUsage()) / 1048576.0);
        }
    };
}

}  // namespace vdbhatch::cli
