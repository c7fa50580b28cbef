#include <sys/resource.h>
#include <unistd.h>
#include <vdbhatch/Error.h>
#include <vdbhatch/util/Allocator.h>
#include <vdbhatch/util/Memory.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>

namespace vdbhatch {

namespace {
constexpr std::size_t kLargest = std::size_t(1) << 60;
constexpr const char* kUnits = "KMGT";
}  // namespace

std::size_t parseByteSize(const std::string& text) {
    const auto bad = [&]() {
        return usageError("memory size '" + text +
                          "' must be a positive number with an optional K, M, G or T suffix");
    };
    std::size_t end = 0;
    while (end < text.size() &&
           (std::isdigit(static_cast<unsigned char>(text[end])) || text[end] == '.'))
        ++end;
    if (end == 0) throw bad();
    double number = 0.0;
    try {
        std::size_t used = 0;
        number = std::stod(text.substr(0, end), &used);
        if (used != end) throw bad();
    } catch (const std::logic_error&) {
        throw bad();
    }
    std::string suffix;
    for (std::size_t i = end; i < text.size(); ++i)
        suffix += static_cast<char>(std::toupper(static_cast<unsigned char>(text[i])));
    double scale = 1.0;
    if (!suffix.empty() && suffix != "B") {
        const char* unit = std::char_traits<char>::find(kUnits, 4, suffix[0]);
        const std::string rest = suffix.substr(1);
        if (!unit || !(rest.empty() || rest == "B" || rest == "IB")) throw bad();
        scale = std::ldexp(1.0, 10 * int(unit - kUnits + 1));
    }
    const double bytes = std::floor(number * scale);
    if (!(bytes >= 1.0)) throw bad();
    if (bytes > double(kLargest)) throw usageError("memory size '" + text + "' is too large");
    return static_cast<std::size_t>(bytes);
}

std::string byteSizeName(std::size_t bytes) {
    int unit = 0;
    while (unit < 4 && bytes != 0 && bytes % 1024 == 0) {
        bytes /= 1024;
        ++unit;
    }
    return std::to_string(bytes) + (unit ? std::string(1, kUnits[unit - 1]) : std::string());
}

std::size_t physicalMemory() {
    const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
    std::size_t bytes = pages > 0 && page > 0 ? std::size_t(pages) * std::size_t(page) : 0;
    // A container's own limit (cgroup v2), where it is a number and smaller.
    std::ifstream cgroup("/sys/fs/cgroup/memory.max");
    unsigned long long limit = 0;
    if (cgroup >> limit && limit > 0 && (bytes == 0 || limit < bytes)) bytes = std::size_t(limit);
    return bytes ? bytes : std::size_t(4) << 30;
}

std::size_t defaultMemoryLimit() {
    // Whole MiB, so that a refusal names it as --help does ("18078M", not "18512760K").
    return physicalMemory() / 4 * 3 >> 20 << 20;
}

std::size_t residentBytes() {
    std::FILE* f = std::fopen("/proc/self/statm", "r");
    if (!f) return 0;
    unsigned long long size = 0, resident = 0;
    const int got = std::fscanf(f, "%llu %llu", &size, &resident);
    std::fclose(f);
    const long page = sysconf(_SC_PAGESIZE);
    return got == 2 && page > 0 ? std::size_t(resident) * std::size_t(page) : 0;
}

std::size_t heldBytes() {
    releaseFreedMemory();
    return residentBytes();
}

std::size_t peakResidentBytes() {
    rusage usage{};
    if (getrusage(RUSAGE_SELF, &usage) != 0 || usage.ru_maxrss < 0) return 0;
    return std::size_t(usage.ru_maxrss) * 1024;  // kilobytes on Linux
}

void checkRoomFor(std::size_t limit, const std::string& what, const std::string& who,
                  std::size_t needed) {
    if (limit == 0) return;
    const std::size_t held = heldBytes();
    if (held + needed > limit) throw memoryLimitError(limit, what, held, who, needed);
}

Error memoryLimitError(std::size_t limit, const std::string& what, std::size_t held,
                       const std::string& who, std::size_t needed) {
    return inputError("--memory-limit " + byteSizeName(limit) + " is too small for " + what +
                      ": the process holds " + byteSizeName(held >> 20 << 20) + " and " + who +
                      " needs about " + byteSizeName(((needed + (1 << 20) - 1) >> 20) << 20) +
                      " more");
}

}  // namespace vdbhatch
