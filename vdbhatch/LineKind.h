/// @file LineKind.h
/// @brief The kinds of line the toolkit makes, in one table: each kind's code in stroke files,
/// its name (options, OBJ groups), its drawing layer and how it is drawn. A new kind is one
/// enumerator and one row (docs/ARCHITECTURE.md).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

namespace vdbhatch {

/// The enumerator is the code a stroke file stores, so existing values never change.
enum class LineKind : std::uint8_t {
    Hatch = 0,       ///< along e1 (the paper's strokes)
    Cross = 1,       ///< along e2 where the surface faces away from the light (Figure 6)
    Silhouette = 2,  ///< occluding contours, found from the view when drawing
    Ridge = 3,       ///< where |k1| is largest along e1 on a convex part (FeatureLines.h)
    Valley = 4,      ///< the same on a concave part
    Suggestive = 5,  ///< suggestive contours, found from the view when drawing
};

constexpr std::size_t kLineKindCount = 6;

struct LineKindInfo {
    LineKind kind;
    const char* name;       ///< "hatch": option values, OBJ groups (`g hatch`)
    const char* layer;      ///< the drawing's layer (SVG Inkscape layer id): "hatches"
    const char* countNoun;  ///< what a count of its drawn paths is called: "hatches"
    /// Traced on the surface and stored in stroke files; otherwise it depends on the view and
    /// is found when drawing.
    bool traced;
    /// Drawn as a filled outline whose width carries tone and taper; otherwise a stroked
    /// centreline of one width.
    bool toned;
};

/// Every kind, in drawing order (layers bottom to top).
const std::array<LineKindInfo, kLineKindCount>& lineKinds();

const LineKindInfo& lineKindInfo(LineKind kind);
inline const char* lineKindName(LineKind kind) { return lineKindInfo(kind).name; }
constexpr std::size_t lineKindIndex(LineKind kind) { return static_cast<std::size_t>(kind); }

/// The traced kind a stroke file stores as @a code; nothing for codes of no such kind.
std::optional<LineKind> tracedKindFromCode(std::uint8_t code);

/// The kind named @a name ("hatch", "cross", ...); nothing when there is none.
std::optional<LineKind> lineKindFromName(const std::string& name);

/// The kinds a comma-separated list of names switches on, indexed by lineKindIndex; a usage
/// error naming @a option and the kinds there are for an unknown name.
std::array<bool, kLineKindCount> lineKindSet(const std::string& list, const std::string& option);

}  // namespace vdbhatch
