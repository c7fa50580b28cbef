// libFuzzer target: the raw importer. The first 8 bytes choose the layout (dims, sample type,
// byte order, spacing); the rest is the file.
#include <vdbhatch/Error.h>
#include <vdbhatch/io/Raw.h>

#include "FuzzUtil.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    if (size < 8) return 0;
    vdbhatch::RawSpec spec;
    for (int a = 0; a < 3; ++a) spec.dims[a] = data[a] | (std::size_t(data[3] >> (2 * a) & 3) << 8);
    static const char* const types[] = {"uint8",  "int8",  "uint16",  "int16",
                                        "uint32", "int32", "float32", "float64"};
    const std::string& path = vdbhatch::fuzz::scratchPath(".raw");
    vdbhatch::fuzz::writeScratch(path, data + 8, size - 8);
    try {
        spec.type = vdbhatch::parseSampleType(types[data[4] & 7]);
        spec.endian = (data[5] & 1) ? vdbhatch::Endian::Big : vdbhatch::Endian::Little;
        const double spacings[] = {1.0, 0.5, 2.0, 0.0, -1.0, 1e-300, 1e300, 0.75};
        for (int a = 0; a < 3; ++a) spec.spacing[a] = spacings[(data[6] >> (2 * a)) & 7];
        const vdbhatch::DenseVolume v = vdbhatch::readRaw(path, spec);
        if (v.values.size() != v.voxelCount()) __builtin_trap();
    } catch (const vdbhatch::Error&) {
    }
    return 0;
}
