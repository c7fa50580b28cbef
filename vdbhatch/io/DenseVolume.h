/// @file DenseVolume.h
/// @brief A dense scalar volume as read from raw or NRRD files, before it becomes a sparse grid.
#pragma once

#include <vdbhatch/util/LargeArray.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace vdbhatch {

/// Voxel (i, j, k) sits at world position origin + (i*sx, j*sy, k*sz): cell-centred samples,
/// the same convention as an OpenVDB grid whose transform is a scale plus translation.
struct DenseVolume {
    std::array<std::size_t, 3> dims{0, 0, 0};
    std::array<double, 3> spacing{1.0, 1.0, 1.0};
    std::array<double, 3> origin{0.0, 0.0, 0.0};
    std::vector<float> values;  ///< x fastest, then y, then z

    std::size_t voxelCount() const { return dims[0] * dims[1] * dims[2]; }
    float& at(std::size_t i, std::size_t j, std::size_t k) {
        return values[(k * dims[1] + j) * dims[0] + i];
    }
    float at(std::size_t i, std::size_t j, std::size_t k) const {
        return values[(k * dims[1] + j) * dims[0] + i];
    }
};

/// Sample types a raw or NRRD file may hold.
enum class SampleType { UInt8, Int8, UInt16, Int16, UInt32, Int32, Float32, Float64 };
enum class Endian { Little, Big };

/// A dense box of samples as a file stores them, not yet decoded. Loading builds the sparse
/// grid straight from these (gridFromSamples), without a float copy of the whole box: a
/// quarter of the memory for 8-bit scans, and one pass fewer.
struct DenseSamples {
    std::array<std::size_t, 3> dims{0, 0, 0};
    std::array<double, 3> spacing{1.0, 1.0, 1.0};
    std::array<double, 3> origin{0.0, 0.0, 0.0};
    SampleType type = SampleType::Float32;
    Endian endian = Endian::Little;
    const unsigned char* data = nullptr;  ///< voxelCount() samples, x fastest
    /// Holds data, unless this is a view: read or inflated into memory, or a raw payload
    /// mapped from its file (mapFileReadOnly), whose pages loading gives back as it goes.
    LargeArray<const unsigned char> owner;

    std::size_t voxelCount() const { return dims[0] * dims[1] * dims[2]; }
    /// The samples as floats.
    DenseVolume decode() const;
    /// A view of @a volume's floats; @a volume must outlive it.
    static DenseSamples viewOf(const DenseVolume& volume);
};

/// @a bytes bytes of uninitialized memory (largeArray): buffers that a read or an inflate
/// fills at once, which zeroing first would only make cost twice.
LargeArray<unsigned char> uninitializedBytes(std::size_t bytes);

std::size_t sampleSize(SampleType type);
const char* sampleTypeName(SampleType type);

/// Calls @a f with a value (unused) of the C++ type that @a type names, so that a template
/// can be chosen by a file's sample type in one place.
template <typename F>
void withSampleType(SampleType type, F&& f) {
    switch (type) {
        case SampleType::UInt8:
            return f(std::uint8_t());
        case SampleType::Int8:
            return f(std::int8_t());
        case SampleType::UInt16:
            return f(std::uint16_t());
        case SampleType::Int16:
            return f(std::int16_t());
        case SampleType::UInt32:
            return f(std::uint32_t());
        case SampleType::Int32:
            return f(std::int32_t());
        case SampleType::Float32:
            return f(float());
        case SampleType::Float64:
            return f(double());
    }
}

/// True when samples stored in @a endian order must be byte-swapped on this host.
bool swapsBytes(Endian endian);

/// The most voxels a reader accepts (2^36, 4096^3): larger headers are refused before anything
/// is allocated. Micro-CT comes at 2048^3 (2^33) and more; whether a volume's grid fits is
/// the memory limit's to say, as the grid is read (docs/INPUT.md).
constexpr int kMaxVoxelsLog2 = 36;
constexpr std::size_t kMaxVoxels = std::size_t(1) << kMaxVoxelsLog2;

/// Checks dims for zero, overflow and the size limit; throws inputError naming @a what.
void checkDims(const std::array<std::size_t, 3>& dims, const std::string& what);

/// Converts @a count samples of @a type from @a bytes into floats, or doubles (exact for every
/// type, for coordinates).
void decodeSamples(const unsigned char* bytes, std::size_t count, SampleType type, Endian endian,
                   float* out);
void decodeSamples(const unsigned char* bytes, std::size_t count, SampleType type, Endian endian,
                   double* out);

}  // namespace vdbhatch
