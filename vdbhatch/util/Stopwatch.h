/// @file Stopwatch.h
/// @brief Seconds since a steady-clock instant: what every stage timing in reports uses.
#pragma once

#include <chrono>

namespace vdbhatch {

inline double secondsSince(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace vdbhatch
