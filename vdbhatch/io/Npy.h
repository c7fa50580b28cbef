/// @file Npy.h
/// @brief NumPy's .npy arrays: probe points in, probe tables out, without Python.
#pragma once

#include <cstddef>
#include <iosfwd>
#include <string>
#include <vector>

namespace vdbhatch {

/// An .npy array, its values decoded to double in C order (last axis fastest).
struct NpyArray {
    std::vector<std::size_t> shape;
    std::vector<double> values;
};

/// Reads format versions 1 to 3 with integer (1, 2 and 4 bytes) or float (4 and 8 bytes)
/// values of either byte order, in C or Fortran order (the latter is reordered to C). Throws
/// Error(Input) naming @a path and the problem; the shape is checked against the file's size
/// before anything is allocated.
NpyArray readNpy(const std::string& path);

/// Writes a 2D float64 array of @a rows x @a columns (row-major @a values), format 1.0.
void writeNpyTable(std::ostream& out, std::size_t columns, std::size_t rows, const double* values);

}  // namespace vdbhatch
