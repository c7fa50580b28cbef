/// @file Volume.h
/// @brief A scalar volume ready for the pipeline: a float OpenVDB grid, its name and its
/// polarity, loaded from .vdb, NRRD or raw files.
#pragma once

#include <openvdb/openvdb.h>

#include <optional>
#include <string>
#include <vector>

#include "Raw.h"

namespace vdbhatch {

/// Which side of the iso-surface is the object (DESIGN: Both polarities).
enum class Polarity {
    LevelSet,  ///< object where value < iso (OpenVDB level sets, signed distance fields)
    Density,   ///< object where value > iso (fog volumes, CT, simulations)
};

const char* polarityName(Polarity p);
/// Parses "levelset" or "density"; throws usageError otherwise.
Polarity parsePolarity(const std::string& name);

struct Volume {
    openvdb::FloatGrid::Ptr grid;
    std::string name;            ///< grid name, empty for unnamed grids
    Polarity polarity = Polarity::Density;
    std::size_t maskedVoxels = 0;  ///< NaN/Inf voxels replaced by the background value
};

struct LoadOptions {
    std::string gridName;                ///< .vdb: grid to open; empty = first scalar grid
    std::optional<RawSpec> raw;          ///< set to read a headerless raw file
    std::optional<Polarity> polarity;    ///< overrides the polarity detected from the grid
};

/// Loads @a path (.vdb, .nrrd, .nhdr, or raw with LoadOptions::raw). Scalar grids of other
/// types are converted to float. NaN and Inf voxels are replaced by the grid's background
/// and counted in Volume::maskedVoxels. Throws Error with a message naming the file.
Volume loadVolume(const std::string& path, const LoadOptions& options = {});

/// What `vdb_hatch info` shows for each grid of a .vdb file.
struct GridInfo {
    std::string name;
    std::string gridClass;   ///< "level set", "fog volume", "staggered", "unknown"
    std::string valueType;   ///< OpenVDB's type name: float, double, vec3s, ...
    bool scalar = false;
    openvdb::Vec3d voxelSize{1.0};
    openvdb::Index64 activeVoxels = 0;
    openvdb::CoordBBox indexBBox;
};

/// Lists the grids of a .vdb file (reads metadata and trees).
std::vector<GridInfo> listGrids(const std::string& path);

/// Makes a sparse float grid from a dense volume: voxels equal to @a background are inactive
/// and compressed into tiles; the transform carries spacing and origin.
openvdb::FloatGrid::Ptr gridFromDense(const DenseVolume& dense, float background);

/// The inverse of gridFromDense: the grid's active bounding box as a dense volume, every voxel
/// read through an accessor (inactive ones and tiles included). Axis-aligned transforms only.
DenseVolume denseFromGrid(const openvdb::FloatGrid& grid);

/// Writes @a grid to a .vdb file atomically (temporary name, then rename). Refuses to
/// overwrite @a input.
void writeVdb(const std::string& path, openvdb::FloatGrid::Ptr grid,
              const std::string& input = {});

/// Initializes OpenVDB once; every entry point that reads or writes grids calls it.
void initialize();

}  // namespace vdbhatch
