#include <openvdb/tools/Statistics.h>
#include <vdbhatch/geometry/KernelChoice.h>
#include <vdbhatch/io/VolumeFile.h>
#include <vdbhatch/util/Path.h>

#include <cstdio>
#include <iostream>
#include <memory>

#include "Commands.h"
#include "VolumeOptions.h"

namespace vdbhatch::cli {

namespace {

void printBBox(const openvdb::CoordBBox& b) {
    if (b.empty()) {
        std::printf("  bbox: empty\n");
        return;
    }
    std::printf("  index bbox: [%d %d %d] .. [%d %d %d] (%d x %d x %d)\n", b.min()[0], b.min()[1],
                b.min()[2], b.max()[0], b.max()[1], b.max()[2], b.dim()[0], b.dim()[1], b.dim()[2]);
}

}  // namespace

Runner addInfoCommand(CLI::App& cmd) {
    auto opts = std::make_shared<VolumeOptions>();
    opts->addTo(cmd);
    return [opts] {
        if (hasExtension(opts->path, ".vdb") && opts->dims.empty()) {
            const auto grids = listGrids(opts->path);
            std::printf("%s: %zu grid%s\n", opts->path.c_str(), grids.size(),
                        grids.size() == 1 ? "" : "s");
            int index = 0;
            for (const GridInfo& g : grids) {
                std::printf("[%d] '%s'  class: %s  type: %s%s\n", index++, g.name.c_str(),
                            g.gridClass.c_str(), g.valueType.c_str(),
                            g.scalar ? "" : "  (not scalar: vdbhatch cannot use it)");
                std::printf("  voxel size: %g %g %g  active voxels: %llu\n", g.voxelSize[0],
                            g.voxelSize[1], g.voxelSize[2],
                            static_cast<unsigned long long>(g.activeVoxels));
                printBBox(g.indexBBox);
            }
            return;
        }
        const Volume v = opts->load();
        const auto& grid = *v.grid;
        std::printf("%s: scalar volume read as a float grid\n", opts->path.c_str());
        const auto vs = grid.voxelSize();
        std::printf("  polarity: %s  voxel size: %g %g %g  background: %g\n",
                    polarityName(v.polarity), vs[0], vs[1], vs[2], grid.background());
        std::printf("  active voxels: %llu  masked NaN/Inf: %zu\n",
                    static_cast<unsigned long long>(grid.activeVoxelCount()), v.maskedVoxels);
        if (grid.activeVoxelCount() > 0) {
            const auto ex = openvdb::tools::minMax(grid.tree());
            std::printf("  active value range: %g .. %g\n", ex.min(), ex.max());
        }
        printBBox(grid.evalActiveVoxelBoundingBox());
        const DataTraits t = analyzeData(v);
        std::printf("  values: %s, estimated noise %.3g (step %.3g); default kernel: %s\n",
                    t.quantized ? "integers" : "not quantized", t.noise, t.step,
                    chooseKernel(t, v.polarity).name().c_str());
    };
}

}  // namespace vdbhatch::cli
