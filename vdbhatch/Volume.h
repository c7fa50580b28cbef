/// @file Volume.h
/// @brief A scalar volume ready for the pipeline: a float OpenVDB grid, its name and its
/// polarity. Every stage takes one; io/VolumeFile.h loads them from .vdb, NRRD or raw files.
#pragma once

#include <openvdb/math/Stats.h>
#include <openvdb/openvdb.h>

#include <optional>
#include <string>

namespace vdbhatch {

/// Which side of the iso-surface is the object (docs/ARCHITECTURE.md: conventions).
enum class Polarity {
    LevelSet,  ///< object where value < iso (OpenVDB level sets, signed distance fields)
    Density,   ///< object where value > iso (fog volumes, CT, simulations)
};

const char* polarityName(Polarity p);
/// Parses "levelset" or "density"; throws usageError otherwise.
Polarity parsePolarity(const std::string& name);

/// A 64-bit hash of every value of @a grid, leaves (values and masks) and tiles, and of where
/// each lies and of the background; the same for any thread count. Stroke files record it so
/// that strokes are not drawn over another scan with the same box and transform (issue 16).
/// Written as 16 hex digits.
std::string volumeFingerprint(const openvdb::FloatGrid& grid);

struct Volume {
    openvdb::FloatGrid::Ptr grid;
    std::string name;  ///< grid name, empty for unnamed grids
    Polarity polarity = Polarity::Density;
    std::size_t maskedVoxels = 0;  ///< NaN/Inf voxels replaced by the background value
    /// The world box the volume was cropped to (--crop): the grid holds the background
    /// outside it, and strokes traced on it are cut to it. Empty when not cropped.
    openvdb::BBoxd crop{};
    /// The smallest and largest of the grid's active values and its background, when the
    /// loader met them while reading (dense files); valueRange() computes it otherwise. Reset
    /// it when the grid's values change.
    std::optional<openvdb::math::MinMax<float>> knownRange{};
};

}  // namespace vdbhatch
