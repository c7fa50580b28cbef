/// @file LittleEndian.h
/// @brief Values to and from little-endian bytes whatever the host's order: the stroke file
/// and the binary PLY export are little-endian on every machine.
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

}  // namespace vdbhatch
