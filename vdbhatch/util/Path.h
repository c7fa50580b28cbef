/// @file Path.h
/// @brief File names: how a command tells a file's format from its name.
#pragma once

#include <vdbhatch/Error.h>

#include <string>

namespace vdbhatch {

/// True when @a path ends with @a extension (".svg"), ignoring ASCII case.
bool hasExtension(const std::string& path, const std::string& extension);

/// Throws an input Error naming @a path when it exists but is a directory, a FIFO, a device
/// or a socket: reading a FIFO or /dev/zero would block or never end (issue 18, row 10). A
/// missing file is left to the reader, which names it.
void checkReadableFile(const std::string& path);

/// The input Error for a file that would not open, with the system's reason taken from errno
/// ("No such file or directory", "Permission denied"): "PATH: cannot open file (REASON)".
Error openFailure(const std::string& path, const std::string& what = "file");

}  // namespace vdbhatch
