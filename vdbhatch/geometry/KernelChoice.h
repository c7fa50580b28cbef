/// @file KernelChoice.h
/// @brief The default derivative kernel for a volume, chosen from its data (docs/CURVATURE.md
/// gives the measurements behind each choice).
#pragma once

#include <vdbhatch/Volume.h>
#include <vdbhatch/geometry/Kernel.h>

namespace vdbhatch {

/// What the data looks like to the kernel choice.
struct DataTraits {
    bool quantized = false;   ///< every sampled value is an integer (8/16-bit origin)
    double noise = 0.0;       ///< estimated noise standard deviation, in value units
    double step = 1.0;        ///< quantization step: 1 for integer data, range/255 otherwise
    double bandVoxels = 0.0;  ///< level sets: narrow-band half-width (background / voxel size)
};

/// Describes the data from a deterministic sample of at most 20000 active voxels: whether
/// values are integers, and the noise, estimated in smooth regions (where the central-difference
/// gradient is below 2% of the value range per voxel) as the robust spread of each voxel's
/// difference from the mean of its six neighbours.
DataTraits analyzeData(const Volume& volume);

/// bspline-qi (4th order) for level sets whose band holds its 3-voxel reach and for smooth
/// float data; bspline for level sets with narrower bands; Gaussian derivatives for quantized
/// or noisy data (noise above a quarter step), sigma 1, 1.5 or 2 voxels as the noise grows
/// past 1 and 4 steps.
KernelSpec chooseKernel(const DataTraits& traits, Polarity polarity);

/// chooseKernel(analyzeData(volume), volume.polarity).
KernelSpec defaultKernel(const Volume& volume);

/// The kernel for the statistics hierarchy: defaultKernel() with Gaussians capped at sigma 1.
/// The hierarchy keeps only per-region maxima of |gradient| and |mean curvature|, quantized to
/// 8 bits for culling and seed probabilities; a wider kernel costs time there, not accuracy
/// that survives the quantization.
KernelSpec statisticsKernel(const Volume& volume);

}  // namespace vdbhatch
