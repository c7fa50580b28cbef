/// @file Raw.h
/// @brief Reading headerless raw volumes, described by the user.
#pragma once

#include <vdbhatch/io/DenseVolume.h>

#include <string>

namespace vdbhatch {

/// What a raw file holds: the user tells, the file cannot.
struct RawSpec {
    std::array<std::size_t, 3> dims{0, 0, 0};
    SampleType type = SampleType::UInt8;
    Endian endian = Endian::Little;
    std::array<double, 3> spacing{1.0, 1.0, 1.0};
};

/// Parses a sample type name: uint8, int8, uint16, int16, uint32, int32, float32, float64.
SampleType parseSampleType(const std::string& name);

/// Reads a raw volume; the file size must equal dims times the sample size exactly.
DenseVolume readRaw(const std::string& path, const RawSpec& spec);
/// The same, its samples left as the file stores them (what loading converts from).
DenseSamples readRawSamples(const std::string& path, const RawSpec& spec);

}  // namespace vdbhatch
