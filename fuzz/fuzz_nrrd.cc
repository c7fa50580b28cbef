// libFuzzer target: the NRRD reader on arbitrary bytes. Anything but a clean vdbhatch::Error
// (a crash, a sanitizer report, another exception, a huge allocation) is a finding.
#include <vdbhatch/Error.h>
#include <vdbhatch/io/Nrrd.h>

#include "FuzzUtil.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string& path = vdbhatch::fuzz::scratchPath(".nrrd");
    vdbhatch::fuzz::writeScratch(path, data, size);
    try {
        const vdbhatch::DenseVolume v = vdbhatch::readNrrd(path);
        if (v.values.size() != v.voxelCount()) __builtin_trap();
    } catch (const vdbhatch::Error&) {
    }
    return 0;
}
