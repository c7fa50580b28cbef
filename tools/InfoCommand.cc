#include <vdbhatch/geometry/KernelChoice.h>
#include <vdbhatch/io/VolumeFile.h>
#include <vdbhatch/util/Path.h>
#include <vdbhatch/util/ValueRange.h>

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

/// `info --verify`: prints what each grid's check found, and fails (exit 3) on any problem.
void verify(const std::string& path) {
    const std::vector<GridCheck> checks = verifyVdb(path);
    std::size_t problems = 0;
    int index = 0;
    std::printf(
        "verify: layout whole: header, metadata, descriptors and transforms inside the file; "
        "the scalar grids' trees walked node by node, every zip block inflated\n");
    for (const GridCheck& c : checks) {
        std::printf("verify: [%d] '%s': %s%s\n", index++, c.name.c_str(), c.summary.c_str(),
                    !c.checked           ? ""
                    : c.problems.empty() ? "; values finite and as recorded"
                                         : "");
        for (const std::string& p : c.problems) std::printf("verify:   problem: %s\n", p.c_str());
        problems += c.problems.size();
    }
    if (problems > 0) {
        throw inputError(path + ": verification found " + std::to_string(problems) + " problem" +
                         (problems == 1 ? "" : "s"));
    }
    std::printf(
        "verify: OK (a .vdb has no checksum: a changed value that stays finite cannot "
        "be seen; docs/INPUT.md)\n");
}

}  // namespace

Runner addInfoCommand(CLI::App& cmd) {
    auto opts = std::make_shared<VolumeOptions>();
    auto check = std::make_shared<bool>(false);
    opts->addTo(cmd);
    cmd.add_flag("--verify", *check,
                 ".vdb: also decode every leaf and zip block, and check that values are finite "
                 "and the active voxels are those the file recorded (exit 3 if not)");
    return [opts, check] {
        if (hasExtension(opts->path, ".vdb") && opts->dims.empty()) {
            const auto grids = listGrids(opts->path);
            std::printf("%s: %zu grid%s\n", opts->path.c_str(), grids.size(),
                        grids.size() == 1 ? "" : "s");
            int index = 0;
            for (const GridInfo& g : grids) {
                std::printf("[%d] '%s'  class: %s  type: %s%s\n", index++, g.name.c_str(),
                            g.gridClass.c_str(), g.valueType.c_str(),
                            !g.scalar   ? "  (not scalar: vdbhatch cannot use it)"
                            : !g.linear ? "  (frustum transform: vdbhatch cannot use it)"
                                        : "");
                if (g.counted) {
                    std::printf("  voxel size: %g %g %g  active voxels: %llu\n", g.voxelSize[0],
                                g.voxelSize[1], g.voxelSize[2],
                                static_cast<unsigned long long>(g.activeVoxels));
                    printBBox(g.indexBBox);
                } else {
                    std::printf("  voxel size: %g %g %g  active voxels: not recorded\n",
                                g.voxelSize[0], g.voxelSize[1], g.voxelSize[2]);
                }
            }
            if (*check) verify(opts->path);
            return;
        }
        if (*check) throw usageError("--verify applies to .vdb files");
        const Volume v = opts->load();
        const auto& grid = *v.grid;
        std::printf("%s: scalar volume read as a float grid\n", opts->path.c_str());
        const auto vs = grid.voxelSize();
        std::printf("  polarity: %s  voxel size: %g %g %g  background: %g\n",
                    polarityName(v.polarity), vs[0], vs[1], vs[2], grid.background());
        std::printf("  active voxels: %llu  masked NaN/Inf: %zu\n",
                    static_cast<unsigned long long>(grid.activeVoxelCount()), v.maskedVoxels);
        if (grid.activeVoxelCount() > 0) {
            const auto ex = activeValueRange(grid.tree());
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
