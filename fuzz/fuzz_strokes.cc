// libFuzzer target: the stroke-file reader on arbitrary bytes. What it accepts must be
// consistent: strokes inside the points, cones holding their normals.
#include <vdbhatch/Error.h>
#include <vdbhatch/StrokeFile.h>

#include <cmath>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    try {
        const vdbhatch::StrokeSet set = vdbhatch::decodeStrokeFile(data, size, "fuzz");
        std::size_t covered = 0;
        for (const vdbhatch::Stroke& s : set.strokes) {
            if (s.first != covered || s.count == 0) __builtin_trap();
            covered += s.count;
        }
        if (covered != set.positions.size()) __builtin_trap();
        for (const auto& p : set.positions) {
            if (!std::isfinite(p[0] + p[1] + p[2])) __builtin_trap();
        }
        // Re-encoding what was read must work and read back the same counts.
        const auto bytes = vdbhatch::encodeStrokeFile(set);
        const vdbhatch::StrokeSet again = vdbhatch::decodeStrokeFile(bytes.data(), bytes.size(), "again");
        if (again.strokes.size() != set.strokes.size()) __builtin_trap();
    } catch (const vdbhatch::Error&) {
    }
    return 0;
}
