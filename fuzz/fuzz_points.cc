// libFuzzer target: the probe's point readers on arbitrary bytes, each of the three ways a
// point file is read (.npy, a NRRD array of any shape, text). Anything but a clean
// vdbhatch::Error (a crash, a sanitizer report, another exception, a huge allocation) is a
// finding.
#include <vdbhatch/Error.h>
#include <vdbhatch/geometry/Probe.h>
#include <vdbhatch/io/Npy.h>
#include <vdbhatch/io/Nrrd.h>

#include <string_view>

#include "FuzzUtil.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string& path = vdbhatch::fuzz::scratchPath(".points");
    vdbhatch::fuzz::writeScratch(path, data, size);
    try {
        const vdbhatch::NpyArray a = vdbhatch::readNpy(path);
        std::size_t count = 1;
        for (std::size_t n : a.shape) count *= n;
        if (a.values.size() != count) __builtin_trap();
    } catch (const vdbhatch::Error&) {
    }
    try {
        const vdbhatch::NrrdArray a = vdbhatch::readNrrdArray(path);
        std::size_t count = 1;
        for (std::size_t n : a.sizes) count *= n;
        if (a.values.size() != count) __builtin_trap();
    } catch (const vdbhatch::Error&) {
    }
    try {
        vdbhatch::parsePoints(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz");
    } catch (const vdbhatch::Error&) {
    }
    return 0;
}
