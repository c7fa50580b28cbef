#include <vdbhatch/Error.h>
#include <vdbhatch/LineKind.h>

namespace vdbhatch {

const std::array<LineKindInfo, kLineKindCount>& lineKinds() {
    // Rows in enumerator order: lineKindInfo indexes by code.
    static const std::array<LineKindInfo, kLineKindCount> kinds = {{
        {LineKind::Hatch, "hatch", "hatches", "hatches", true, true},
        {LineKind::Cross, "cross", "cross-hatches", "cross-hatches", true, true},
        {LineKind::Silhouette, "silhouette", "silhouettes", "silhouette paths", false, false},
        {LineKind::Ridge, "ridge", "ridges", "ridges", true, false},
        {LineKind::Valley, "valley", "valleys", "valleys", true, false},
        {LineKind::Suggestive, "suggestive", "suggestive-contours", "suggestive contour paths",
         false, false},
    }};
    return kinds;
}

const LineKindInfo& lineKindInfo(LineKind kind) { return lineKinds()[lineKindIndex(kind)]; }

std::optional<LineKind> tracedKindFromCode(std::uint8_t code) {
    if (code >= kLineKindCount || !lineKinds()[code].traced) return std::nullopt;
    return lineKinds()[code].kind;
}

std::optional<LineKind> lineKindFromName(const std::string& name) {
    for (const LineKindInfo& k : lineKinds()) {
        if (name == k.name) return k.kind;
    }
    return std::nullopt;
}

std::array<bool, kLineKindCount> lineKindSet(const std::string& list, const std::string& option) {
    std::array<bool, kLineKindCount> on{};
    std::size_t start = 0;
    while (true) {
        const std::size_t end = list.find(',', start);
        const std::string name = list.substr(start, end == std::string::npos ? end : end - start);
        const std::optional<LineKind> kind = lineKindFromName(name);
        if (!kind) {
            std::string names;
            for (const LineKindInfo& k : lineKinds())
                names += (names.empty() ? "" : ", ") + std::string(k.name);
            throw usageError(option + ": unknown kind '" + name + "' (use " + names + ")");
        }
        on[lineKindIndex(*kind)] = true;
        if (end == std::string::npos) break;
        start = end + 1;
    }
    return on;
}

}  // namespace vdbhatch
