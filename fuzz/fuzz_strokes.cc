// libFuzzer target: the stroke-file reader on arbitrary bytes, as they are and with the CRC
// repaired (random bytes almost never carry a valid CRC, and the checks behind it, counts,
// indices, kinds, boxes, are what the repaired copy reaches). What the reader accepts must be
// consistent: strokes cover the points in order, positions are finite, and it re-encodes.
#include <vdbhatch/Error.h>
#include <vdbhatch/trace/StrokeFile.h>
#include <zlib.h>

#include <cmath>
#include <vector>

namespace {

void check(const unsigned char* data, size_t size) {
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
        const auto bytes = vdbhatch::encodeStrokeFile(set);
        const vdbhatch::StrokeSet again =
            vdbhatch::decodeStrokeFile(bytes.data(), bytes.size(), "again");
        if (again.strokes.size() != set.strokes.size()) __builtin_trap();
    } catch (const vdbhatch::Error&) {
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    check(data, size);
    if (size >= 4) {
        std::vector<unsigned char> fixed(data, data + size);
        const uLong crc = crc32_z(0L, fixed.data(), size - 4);
        for (int i = 0; i < 4; ++i)
            fixed[size - 4 + i] = static_cast<unsigned char>(crc >> (8 * i));
        check(fixed.data(), size);
    }
    return 0;
}
