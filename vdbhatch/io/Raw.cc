#include <vdbhatch/Error.h>
#include <vdbhatch/io/Raw.h>
#include <vdbhatch/util/Path.h>

#include <cmath>
#include <fstream>
#include <map>

namespace vdbhatch {

SampleType parseSampleType(const std::string& name) {
    static const std::map<std::string, SampleType> types = {
        {"uint8", SampleType::UInt8},     {"int8", SampleType::Int8},
        {"uint16", SampleType::UInt16},   {"int16", SampleType::Int16},
        {"uint32", SampleType::UInt32},   {"int32", SampleType::Int32},
        {"float32", SampleType::Float32}, {"float64", SampleType::Float64},
    };
    const auto it = types.find(name);
    if (it == types.end()) {
        throw usageError("unknown sample type '" + name +
                         "' (use uint8, int8, uint16, int16, uint32, int32, float32, float64)");
    }
    return it->second;
}

DenseVolume readRaw(const std::string& path, const RawSpec& spec) {
    return readRawSamples(path, spec).decode();
}

DenseSamples readRawSamples(const std::string& path, const RawSpec& spec) {
    checkDims(spec.dims, path);
    for (double s : spec.spacing) {
        if (!(s > 0.0) || !std::isfinite(s)) throw usageError(path + ": spacing must be positive");
    }
    std::ifstream in(path, std::ios::binary | std::ios::ate);
    if (!in) throw openFailure(path);
    const std::size_t fileSize = static_cast<std::size_t>(in.tellg());
    const std::size_t count = spec.dims[0] * spec.dims[1] * spec.dims[2];
    const std::size_t bytes = count * sampleSize(spec.type);
    if (fileSize != bytes) {
        throw inputError(path + ": file holds " + std::to_string(fileSize) + " bytes but " +
                         std::to_string(spec.dims[0]) + "x" + std::to_string(spec.dims[1]) + "x" +
                         std::to_string(spec.dims[2]) + " " + sampleTypeName(spec.type) +
                         " needs " + std::to_string(bytes));
    }
    DenseSamples volume;
    volume.owner = mapFileReadOnly(path, 0, bytes);
    if (!volume.owner) {
        auto read = uninitializedBytes(bytes);
        in.seekg(0);
        if (!in.read(reinterpret_cast<char*>(read.get()), static_cast<std::streamsize>(bytes)))
            throw inputError(path + ": read failed");
        volume.owner = std::move(read);
    }
    volume.data = volume.owner.get();
    volume.dims = spec.dims;
    volume.spacing = spec.spacing;
    volume.type = spec.type;
    volume.endian = spec.endian;
    return volume;
}

}  // namespace vdbhatch
