#include <vdbhatch/util/Text.h>

namespace vdbhatch {

namespace {

/// The length of the well-formed UTF-8 sequence starting at @a s[i], or 0 if there is none
/// (RFC 3629: shortest form, no surrogates, at most U+10FFFF).
std::size_t sequenceLength(const std::string& s, std::size_t i) {
    const auto byte = [&](std::size_t k) { return static_cast<unsigned char>(s[k]); };
    const unsigned char b = byte(i);
    std::size_t n;
    unsigned lo = 0x80, hi = 0xBF;  // the second byte's range
    if (b < 0x80) return 1;
    if (b >= 0xC2 && b <= 0xDF) {
        n = 2;
    } else if (b >= 0xE0 && b <= 0xEF) {
        n = 3;
        if (b == 0xE0) lo = 0xA0;  // overlong
        if (b == 0xED) hi = 0x9F;  // surrogates
    } else if (b >= 0xF0 && b <= 0xF4) {
        n = 4;
        if (b == 0xF0) lo = 0x90;  // overlong
        if (b == 0xF4) hi = 0x8F;  // beyond U+10FFFF
    } else {
        return 0;
    }
    if (i + n > s.size()) return 0;
    if (byte(i + 1) < lo || byte(i + 1) > hi) return 0;
    for (std::size_t k = 2; k < n; ++k) {
        if (byte(i + k) < 0x80 || byte(i + k) > 0xBF) return 0;
    }
    return n;
}

}  // namespace

std::string printable(const std::string& name) {
    static const std::string kReplacement = "\xEF\xBF\xBD";  // U+FFFD
    std::string out;
    out.reserve(name.size());
    for (std::size_t i = 0; i < name.size();) {
        const std::size_t n = sequenceLength(name, i);
        const auto b = static_cast<unsigned char>(name[i]);
        if (n == 0 || (n == 1 && (b < 0x20 || b == 0x7F))) {
            out += kReplacement;
            ++i;
        } else {
            out.append(name, i, n);
            i += n;
        }
    }
    return out;
}

}  // namespace vdbhatch
