/// @file Text.h
/// @brief Names that come from files, made safe to show: in a terminal, an SVG or a JSON
/// report.
#pragma once

#include <string>

namespace vdbhatch {

/// @a name as valid UTF-8 without control characters: every byte that does not start or
/// continue a well-formed UTF-8 sequence (overlong forms and surrogates included) and every
/// control character (U+0000 to U+001F, U+007F) becomes U+FFFD. A grid name read from a
/// file can hold anything; shown raw it breaks an SVG's XML, a report's JSON, or a terminal.
std::string printable(const std::string& name);

}  // namespace vdbhatch
