#include <vdbhatch/io/VolumeFile.h>
#include <vdbhatch/util/AtomicFile.h>

#include <iostream>
#include <memory>

#include "Commands.h"
#include "VolumeOptions.h"

namespace vdbhatch::cli {

Runner addImportCommand(CLI::App& cmd) {
    auto opts = std::make_shared<VolumeOptions>();
    auto out = std::make_shared<std::string>();
    auto name = std::make_shared<std::string>("density");
    opts->addTo(cmd);
    cmd.add_option("-o,--output", *out, "output .vdb file")->required();
    cmd.add_option("--name", *name, "name of the written grid")->capture_default_str();
    return [opts, out, name] {
        checkOutputPath(*out, opts->path);
        Volume v = opts->load();
        v.grid->setName(v.name.empty() ? *name : v.name);
        if (v.polarity == Polarity::LevelSet) v.grid->setGridClass(openvdb::GRID_LEVEL_SET);
        writeVdb(*out, v.grid, opts->path);
        std::cerr << "wrote " << *out << ": grid '" << v.grid->getName() << "', "
                  << v.grid->activeVoxelCount() << " active voxels, voxel size "
                  << v.grid->voxelSize() << "\n";
    };
}

}  // namespace vdbhatch::cli
