// libFuzzer target: the .vdb reader on arbitrary bytes, through the layout check
// (VdbLayout.h) and OpenVDB's own reading of what passes it. Anything but a clean
// vdbhatch::Error (a crash, a sanitizer report, another exception, a huge allocation) is a
// finding.
#include <vdbhatch/Error.h>
#include <vdbhatch/io/VolumeFile.h>

#include "FuzzUtil.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string& path = vdbhatch::fuzz::scratchPath(".vdb");
    vdbhatch::fuzz::writeScratch(path, data, size);
    try {
        for (const vdbhatch::GridCheck& c : vdbhatch::verifyVdb(path)) {
            if (c.checked && c.summary.empty()) __builtin_trap();
        }
    } catch (const vdbhatch::Error&) {
    }
    try {
        const vdbhatch::Volume v = vdbhatch::loadVolume(path);
        if (!v.grid) __builtin_trap();
    } catch (const vdbhatch::Error&) {
    }
    return 0;
}
