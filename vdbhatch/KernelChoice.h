/// @file KernelChoice.h
/// @brief The default derivative kernel for a volume, chosen from its data (docs/CURVATURE.md
/// gives the measurements behind each choice).
#pragma once

#include "Kernel.h"
#include "Volume.h"

namespace vdbhatch {

/// What the data looks like to the kernel choice.
struct DataTraits {
    bool quantized = false;   ///< every sampled value is an integer (8/16-bit origin)
    double noise = 0.0;       ///< estimated noise standard deviation, in value units
    double edgeContrast = 0.0;  ///< typical |gradient| * voxel where the data changes
};

/// Samples up to a few thousand active voxels, deterministically, to describe the data.
DataTraits analyzeData(const openvdb::FloatGrid& grid);

/// An accurate kernel for level sets and smooth float data, a smoothing one for quantized
/// or noisy data, wider as the estimated noise grows.
KernelSpec defaultKernel(const Volume& volume);

}  // namespace vdbhatch
