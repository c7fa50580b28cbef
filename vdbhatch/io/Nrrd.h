/// @file Nrrd.h
/// @brief Reading and writing 3D scalar NRRD files (.nrrd, and detached .nhdr headers).
#pragma once

#include <vdbhatch/io/DenseVolume.h>

#include <string>

namespace vdbhatch {

/// Reads a 3D scalar NRRD: encodings raw and gzip, sample types of SampleType, `sizes`, and
/// either `spacings` or `space directions` (axis-aligned only) with `space origin`. A
/// detached header names its data with `data file`. Throws Error(Input) naming the file and the
/// problem; sizes are checked against the data before the volume is allocated.
DenseVolume readNrrd(const std::string& path);

/// Writes @a volume as a single-file NRRD with raw little-endian encoding, float32 samples
/// (or uint8 when @a asUInt8, values rounded and clamped to 0..255), with `space directions`
/// and `space origin` so peers such as Teem place voxels at the same world positions.
void writeNrrd(const std::string& path, const DenseVolume& volume, bool asUInt8 = false);

}  // namespace vdbhatch
