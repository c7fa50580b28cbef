#include <sys/stat.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/util/Path.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>

namespace vdbhatch {

bool hasExtension(const std::string& path, const std::string& extension) {
    if (path.size() < extension.size()) return false;
    return std::equal(extension.begin(), extension.end(), path.end() - extension.size(),
                      [](char a, char b) {
                          return std::tolower(static_cast<unsigned char>(a)) ==
                                 std::tolower(static_cast<unsigned char>(b));
                      });
}

void checkReadableFile(const std::string& path) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) return;
    if (S_ISDIR(st.st_mode)) throw inputError(path + ": is a directory");
    if (!S_ISREG(st.st_mode))
        throw inputError(path + ": is not a regular file (a FIFO, device or socket)");
}

Error openFailure(const std::string& path, const std::string& what) {
    const int saved = errno;
    return inputError(path + ": cannot open " + what + " (" +
                      (saved ? std::strerror(saved) : "unknown reason") + ")");
}

}  // namespace vdbhatch
