#include <vdbhatch/Error.h>
#include <vdbhatch/io/DenseVolume.h>
#include <vdbhatch/util/LittleEndian.h>

#include <cstring>

namespace vdbhatch {

std::size_t sampleSize(SampleType type) {
    switch (type) {
        case SampleType::UInt8:
        case SampleType::Int8:
            return 1;
        case SampleType::UInt16:
        case SampleType::Int16:
            return 2;
        case SampleType::UInt32:
        case SampleType::Int32:
        case SampleType::Float32:
            return 4;
        case SampleType::Float64:
            return 8;
    }
    return 1;
}

const char* sampleTypeName(SampleType type) {
    switch (type) {
        case SampleType::UInt8:
            return "uint8";
        case SampleType::Int8:
            return "int8";
        case SampleType::UInt16:
            return "uint16";
        case SampleType::Int16:
            return "int16";
        case SampleType::UInt32:
            return "uint32";
        case SampleType::Int32:
            return "int32";
        case SampleType::Float32:
            return "float32";
        case SampleType::Float64:
            return "float64";
    }
    return "?";
}

void checkDims(const std::array<std::size_t, 3>& dims, const std::string& what) {
    std::size_t count = 1;
    for (std::size_t d : dims) {
        if (d == 0) throw inputError(what + ": a size is zero");
        if (d > kMaxVoxels || count > kMaxVoxels / d) {
            throw inputError(what + ": sizes " + std::to_string(dims[0]) + " x " +
                             std::to_string(dims[1]) + " x " + std::to_string(dims[2]) +
                             " exceed the limit of " + std::to_string(kMaxVoxels) + " voxels");
        }
        count *= d;
    }
}

namespace {

template <typename T, typename Out>
void decodeAs(const unsigned char* bytes, std::size_t count, bool swap, Out* out) {
    for (std::size_t i = 0; i < count; ++i) {
        out[i] = static_cast<Out>(loadSample<T>(bytes + i * sizeof(T), swap));
    }
}

template <typename Out>
void decodeInto(const unsigned char* bytes, std::size_t count, SampleType type, Endian endian,
                Out* out) {
    const bool swap = swapsBytes(endian);
    withSampleType(type, [&](auto sample) {
        using T = decltype(sample);
        decodeAs<T>(bytes, count, swap && sizeof(T) > 1, out);
    });
}

}  // namespace

void decodeSamples(const unsigned char* bytes, std::size_t count, SampleType type, Endian endian,
                   float* out) {
    decodeInto(bytes, count, type, endian, out);
}

void decodeSamples(const unsigned char* bytes, std::size_t count, SampleType type, Endian endian,
                   double* out) {
    decodeInto(bytes, count, type, endian, out);
}

bool swapsBytes(Endian endian) { return (endian == Endian::Big) == kHostIsLittleEndian; }

DenseVolume DenseSamples::decode() const {
    DenseVolume volume;
    volume.dims = dims;
    volume.spacing = spacing;
    volume.origin = origin;
    volume.values.resize(voxelCount());
    decodeSamples(data, voxelCount(), type, endian, volume.values.data());
    return volume;
}

DenseSamples DenseSamples::viewOf(const DenseVolume& volume) {
    DenseSamples s;
    s.dims = volume.dims;
    s.spacing = volume.spacing;
    s.origin = volume.origin;
    s.type = SampleType::Float32;
    s.endian = kHostIsLittleEndian ? Endian::Little : Endian::Big;
    s.data = reinterpret_cast<const unsigned char*>(volume.values.data());
    return s;
}

LargeArray<unsigned char> uninitializedBytes(std::size_t bytes) {
    return largeArray<unsigned char>(bytes);
}

}  // namespace vdbhatch
