#include <vdbhatch/LineKind.h>

namespace vdbhatch {

const std::array<LineKindInfo, kLineKindCount>& lineKinds() {
    // Rows in enumerator order: lineKindInfo indexes by code.
    static const std::array<LineKindInfo, kLineKindCount> kinds = {{
        {LineKind::Hatch, "hatch", "hatches", "hatches", true, true},
        {LineKind::Cross, "cross", "cross-hatches", "cross-hatches", true, true},
        {LineKind::Silhouette, "silhouette", "silhouettes", "silhouette paths", false, false},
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

}  // namespace vdbhatch
