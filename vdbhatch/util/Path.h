/// @file Path.h
/// @brief File names: how a command tells a file's format from its name.
#pragma once

#include <string>

namespace vdbhatch {

/// True when @a path ends with @a extension (".svg"), ignoring ASCII case.
bool hasExtension(const std::string& path, const std::string& extension);

}  // namespace vdbhatch
