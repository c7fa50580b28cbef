/// @file LittleEndian.h
/// @brief Values to and from little-endian bytes whatever the host's order: the stroke file
/// and the binary PLY export are little-endian on every machine; raw and NRRD samples come in
/// either order.
#pragma once

#include <cstddef>
#include <cstring>

namespace vdbhatch {

/// The byte order is a compile-time fact (GCC and Clang define it).
constexpr bool kHostIsLittleEndian = __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__;

/// Writes the sizeof(T) bytes of @a v to @a out, least significant first.
template <class T>
void toLittleEndian(T v, unsigned char* out) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    for (std::size_t i = 0; i < sizeof(T); ++i)
        out[i] = b[kHostIsLittleEndian ? i : sizeof(T) - 1 - i];
}

/// The value whose sizeof(T) bytes at @a in are least significant first.
template <class T>
T fromLittleEndian(const unsigned char* in) {
    unsigned char b[sizeof(T)];
    for (std::size_t i = 0; i < sizeof(T); ++i)
        b[kHostIsLittleEndian ? i : sizeof(T) - 1 - i] = in[i];
    T v;
    std::memcpy(&v, b, sizeof(T));
    return v;
}

/// The value stored at @a p in the host's byte order, or in the other one when @a swap.
template <class T>
T loadSample(const unsigned char* p, bool swap) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, p, sizeof(T));
    if (swap) {
        for (std::size_t i = 0; i < sizeof(T) / 2; ++i) {
            const unsigned char t = b[i];
            b[i] = b[sizeof(T) - 1 - i];
            b[sizeof(T) - 1 - i] = t;
        }
    }
    T v;
    std::memcpy(&v, b, sizeof(T));
    return v;
}

}  // namespace vdbhatch
