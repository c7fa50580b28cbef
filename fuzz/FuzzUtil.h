/// @file FuzzUtil.h
/// @brief What the fuzz targets share: the input as a file (the readers take paths), and the
/// rule that only vdbhatch::Error may escape a reader.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace vdbhatch::fuzz {

/// A per-process file in /dev/shm (or /tmp) holding the current input.
inline const std::string& scratchPath(const char* suffix) {
    static const std::string path = [&] {
        const char* dir = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
        return std::string(dir) + "/vdbhatch-fuzz-" + std::to_string(getpid()) + suffix;
    }();
    return path;
}

inline void writeScratch(const std::string& path, const uint8_t* data, size_t size) {
    FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) std::abort();
    if (size && std::fwrite(data, 1, size, f) != size) std::abort();
    std::fclose(f);
}

}  // namespace vdbhatch::fuzz
