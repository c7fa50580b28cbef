#include "VolumeOptions.h"

#include <vdbhatch/Error.h>
#include <vdbhatch/io/VolumeFile.h>
#include <vdbhatch/util/Allocator.h>
#include <vdbhatch/util/AtomicFile.h>
#include <vdbhatch/util/Memory.h>

#include <cstdio>
#include <iostream>

namespace vdbhatch::cli {

void VolumeOptions::addTo(CLI::App& cmd) {
    cmd.add_option("VOLUME", path, "input volume: .vdb, .nrrd/.nhdr, or raw with --dims")
        ->required();
    cmd.add_option("--grid", grid, ".vdb: name of the grid to use (default: first scalar grid)");
    cmd.add_option("--dims", dims, "raw input: sizes X Y Z (x fastest)")
        ->expected(3)
        ->check(CLI::PositiveNumber);  // unsigned: -32 would wrap around
    cmd.add_option("--type", type,
                   "raw input: sample type uint8|int8|uint16|int16|uint32|int32|float32|float64")
        ->capture_default_str();
    cmd.add_option("--endian", endian, "raw input: little|big")->capture_default_str();
    cmd.add_option("--spacing", spacing, "raw input: voxel spacing sx sy sz (default 1 1 1)")
        ->expected(3);
    cmd.add_option("--polarity", polarity,
                   "levelset (object where value < iso) or density (value > iso); default: "
                   "levelset for OpenVDB level-set grids, density otherwise");
    addCropTo(cmd);
}

void VolumeOptions::addCropTo(CLI::App& cmd) {
    cmd.add_option("--crop", crop,
                   "X0 Y0 Z0 X1 Y1 Z1: keep only this world-space box of the volume (a scan's "
                   "out-of-field corners, a table); strokes are cut to it")
        ->expected(6);
}

LoadOptions VolumeOptions::loadOptions() const {
    LoadOptions options;
    options.gridName = grid;
    if (!polarity.empty()) options.polarity = parsePolarity(polarity);
    if (crop.size() == 6) {
        options.crop = openvdb::BBoxd(openvdb::Vec3d(crop[0], crop[1], crop[2]),
                                      openvdb::Vec3d(crop[3], crop[4], crop[5]));
        checkCrop(*options.crop);  // before any work
    }
    if (!dims.empty()) {
        RawSpec raw;
        for (int i = 0; i < 3; ++i) raw.dims[i] = dims[i];
        raw.type = parseSampleType(type);
        if (endian != "little" && endian != "big") {
            throw usageError("--endian must be little or big, not '" + endian + "'");
        }
        raw.endian = endian == "big" ? Endian::Big : Endian::Little;
        if (!spacing.empty()) {
            for (int i = 0; i < 3; ++i) raw.spacing[i] = spacing[i];
        }
        options.raw = raw;
    } else if (!spacing.empty()) {
        throw usageError(
            "--spacing applies to raw input (with --dims); NRRD and .vdb files "
            "carry their own spacing");
    }
    return options;
}

Volume VolumeOptions::load(std::size_t memoryLimit) const {
    LoadOptions options = loadOptions();
    options.memoryLimit = memoryLimit;
    Volume volume = loadVolume(path, options);
    if (volume.maskedVoxels > 0) {
        std::cerr << "warning: " << path << ": " << volume.maskedVoxels
                  << " NaN/Inf voxels replaced by the background value "
                  << volume.grid->background() << "\n";
    }
    leaveToExit(volume.grid);  // the process's end frees it, not the command's
    return volume;
}

void writeOutput(const std::string& path, const std::string& input,
                 const std::function<void(std::ostream&)>& write) {
    if (path.empty()) {
        write(std::cout);
        return;
    }
    AtomicFile file(path, input);
    write(file.stream());
    file.commit();
}

void MemoryOption::addTo(CLI::App& cmd, const std::string& effect) {
    cmd.add_option(
        "--memory-limit", text,
        "memory the run may hold, for example 1G or 512M (K, M, G, T: powers of 1024); a volume "
        "whose grid would pass it is refused (exit 3) while it is read; " +
            effect + " (default: 3/4 of this machine's memory, " +
            byteSizeName(defaultMemoryLimit()) + ")");
}

std::size_t MemoryOption::bytes() const {
    return text.empty() ? defaultMemoryLimit() : parseByteSize(text);
}

void MemoryOption::checkHeld(std::size_t limit, const std::string& what) {
    const std::size_t held = heldBytes();
    if (held > limit) {
        throw inputError("--memory-limit " + byteSizeName(limit) +
                         " is too small: the process holds " +
                         byteSizeName(((held >> 20) + 1) << 20) + " with " + what + " loaded");
    }
}

void KernelOption::addTo(CLI::App& cmd, const std::string& byDefault) {
    cmd.add_option("--kernel", name,
                   "derivative kernel: " + kernelChoices("|") +
                       " (sigma in voxels, 0.5 to 4); default: " + byDefault +
                       " (docs/CURVATURE.md)");
}

std::optional<KernelSpec> KernelOption::parse() const {
    if (name.empty()) return std::nullopt;
    return KernelSpec::parse(name);
}

KernelSpec KernelOption::resolve(const Volume& volume,
                                 KernelSpec (*fallback)(const Volume&)) const {
    const std::optional<KernelSpec> k = parse();
    return k ? *k : fallback(volume);
}

}  // namespace vdbhatch::cli
