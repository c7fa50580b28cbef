/// @file Json.h
/// @brief JSON for reports and the stroke file's options, through nlohmann-json. Keys keep the
/// order they are set in. Not installed: the library's interface has no JSON in it.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>

namespace vdbhatch {

using Json = nlohmann::ordered_json;

/// @a v as a JSON number of 9 significant digits, as "%.9g" writes it: enough for a float
/// option to read back exactly, and integral values become integers ("2", not "2.0").
inline Json jsonNumber(double v) {
    if (!std::isfinite(v)) return nullptr;
    char text[32];
    std::snprintf(text, sizeof(text), "%.9g", v);
    const double rounded = std::strtod(text, nullptr);
    if (rounded == std::trunc(rounded) && std::abs(rounded) < 9007199254740992.0) {
        return static_cast<std::int64_t>(rounded);
    }
    return rounded;
}

}  // namespace vdbhatch
