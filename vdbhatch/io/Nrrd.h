/// @file Nrrd.h
/// @brief Reading and writing 3D scalar NRRD files (.nrrd, and detached .nhdr headers).
#pragma once

#include <vdbhatch/io/DenseVolume.h>

#include <iosfwd>
#include <string>
#include <vector>

namespace vdbhatch {

/// Reads a 3D scalar NRRD: encodings raw and gzip, sample types of SampleType, `sizes`, and
/// either `spacings` or `space directions` (axis-aligned only) with `space origin`. A
/// detached header names its data with `data file`. Throws Error(Input) naming the file and the
/// problem; sizes are checked against the data before the volume is allocated.
DenseVolume readNrrd(const std::string& path);
/// The same, its samples left as the file stores them (what loading converts from).
DenseSamples readNrrdSamples(const std::string& path);

/// A NRRD array of any shape, its samples decoded to double: point lists and tables.
struct NrrdArray {
    std::vector<std::size_t> sizes;  ///< fastest axis first, as the header's `sizes`
    std::vector<double> values;
};

/// Reads a NRRD of 1 to 16 axes with readNrrd's encodings and sample types, every sample as a
/// double (exact for all of them). Throws Error(Input) naming the file and the problem.
NrrdArray readNrrdArray(const std::string& path);

/// Writes @a rows rows of @a columns doubles (row-major @a values) as a 2D NRRD,
/// `sizes: COLUMNS ROWS`, raw little-endian, with the key/value pair `columns:=NAMES` (comma
/// separated). NRRD has no empty axes, so a table without rows is refused (Error(Usage)).
void writeNrrdTable(std::ostream& out, std::size_t columns, std::size_t rows, const double* values,
                    const std::string& columnNames);

/// Writes @a volume as a single-file NRRD with raw little-endian encoding, float32 samples
/// (or uint8 when @a asUInt8, values rounded and clamped to 0..255), with `space directions`
/// and `space origin` so peers such as Teem place voxels at the same world positions.
void writeNrrd(const std::string& path, const DenseVolume& volume, bool asUInt8 = false);

}  // namespace vdbhatch
