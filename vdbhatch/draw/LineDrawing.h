/// @file LineDrawing.h
/// @brief A vector line drawing of traced strokes from a camera: each stroke split where the
/// iso-surface hides it or it turns away, toned by line width from the lighting and tapered
/// at its ends, plus the surface's occluding contours, all simplified in screen space. What
/// `vdb_hatch draw` writes as SVG, PDF or PNG (DrawingWriter.h).
#pragma once

#include <openvdb/openvdb.h>
#include <vdbhatch/LineKind.h>
#include <vdbhatch/Volume.h>
#include <vdbhatch/draw/Camera.h>
#include <vdbhatch/draw/SuggestiveContours.h>
#include <vdbhatch/geometry/Kernel.h>
#include <vdbhatch/trace/StrokeSet.h>
#include <vdbhatch/trace/StrokeTracer.h>
#include <vdbhatch/util/Ranks.h>

#include <array>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace vdbhatch {

/// DrawOptions::kinds by default: every kind but suggestive contours, which are drawn when
/// asked for. On a scan's flat faces noise crosses kr = 0 everywhere (engine at gauss:1: 227
/// paths of squiggles, docs/FEATURES.md); on smooth organic shapes they carry the form.
constexpr std::array<bool, kLineKindCount> defaultLineKinds() {
    std::array<bool, kLineKindCount> all{};
    for (bool& on : all) on = true;
    all[lineKindIndex(LineKind::Suggestive)] = false;
    return all;
}

struct DrawOptions {
    int width = 600, height = 600;         ///< the page, in px (pt in PDF)
    openvdb::Vec3d light = kDefaultLight;  ///< towards the light, world space
    double lineWidth = 1.2;                ///< a hatch line in full shadow, px
    double lightWidth = 0.3;               ///< its width in full light, as a fraction of lineWidth
    double taper = 0.2;            ///< fraction of a stroke at each end over which it narrows
    double silhouetteWidth = 1.6;  ///< px
    double featureWidth = 1.1;     ///< ridge and valley lines (untoned traced kinds), px
    double suggestiveWidth = 1.0;  ///< suggestive contours, px
    SuggestiveOptions suggestive;
    double tolerance = 0.2;      ///< simplification: largest distance a point moves, px
    double minContour = 6.0;     ///< contour curves shorter on screen are dropped, px
    double sampleSpacing = 4.0;  ///< visibility is tested at least this often along a line, px
    /// The kinds drawn, indexed by lineKindIndex.
    std::array<bool, kLineKindCount> kinds = defaultLineKinds();
    bool grey = false;  ///< also tone each line by grey (lighter in light)
    /// The kernel that reconstructs the surface; by default the one the strokes were traced
    /// with (tracedKernel), else the volume's default (defaultKernel).
    std::optional<KernelSpec> kernel;
    /// The volume's name in the drawing's title ("NAME at iso V") when its grid has none.
    std::string volumeName = "volume";
    /// Bytes the process may hold (0: no limit): before the reconstructed surface and before
    /// the contours' mesh, a stage that would take the process past it is refused (an input
    /// Error, exit 3), so a drawing is either the same as without a limit or not made.
    std::size_t memoryLimit = 0;
    /// Under mpirun (issue 15): every rank tests a share of the lines for visibility and
    /// takes the contours' normals at a share of the mesh's vertices, and all gather the
    /// rest, so every rank ends with the drawing one process makes. Collective.
    Ranks* ranks = nullptr;
};

/// One drawn line: a centreline in page coordinates with a width at each point.
struct DrawnPath {
    std::vector<openvdb::Vec2d> page;   ///< px from the top-left corner, y down
    std::vector<float> widths;          ///< px
    std::vector<openvdb::Vec3d> world;  ///< the surface points the page points show
    bool closed = false;
    float grey = 0.f;  ///< 0 black .. 1 white
};

struct DrawStats {
    std::size_t strokesIn = 0, contoursIn = 0, suggestiveIn = 0, pointsTested = 0;
    std::size_t contourMeshFaces = 0;
    std::size_t contourSegments = 0;  ///< of the contours' zero set, before chaining
    /// The volume's leaves, and those the reconstructed surface kept (SurfaceBand).
    std::size_t leaves = 0, surfaceLeaves = 0;
    /// The volume's leaves let go of, beyond the surface's reach (drawStrokes of a Volume&&).
    std::size_t trimmedLeaves = 0;
    std::size_t pointsBeforeSimplify = 0, pointsAfterSimplify = 0;
    double surfaceSeconds = 0.0, contourSeconds = 0.0, strokeSeconds = 0.0, silhouetteSeconds = 0.0;
    double suggestiveSeconds = 0.0;  ///< finding and drawing them
};

struct Drawing {
    int width = 0, height = 0;
    std::string title;
    openvdb::Vec3d eye{0.0};  ///< the camera's position, world space
    /// One layer of paths per kind, indexed by lineKindIndex, drawn in table order.
    std::array<std::vector<DrawnPath>, kLineKindCount> layers;
    DrawStats stats;

    std::vector<DrawnPath>& paths(LineKind k) { return layers[lineKindIndex(k)]; }
    const std::vector<DrawnPath>& paths(LineKind k) const { return layers[lineKindIndex(k)]; }
    std::size_t pathCount() const;
    std::size_t pointCount() const;
};

/// Page position (px, y down) of world point @a p, false when it is behind the eye.
bool projectToPage(const glm::dmat4& viewProjection, int width, int height, const openvdb::Vec3d& p,
                   openvdb::Vec2d& page);

/// Called with a stage name and the fraction of it done, from any thread but one at a time.
using DrawProgress = std::function<void(const char*, double)>;

/// The visible parts of @a strokes (traced on @a volume at the iso-value their source names)
/// and of the surface's contours, seen through @a camera. Deterministic for any thread count.
Drawing drawStrokes(const StrokeSet& strokes, const Volume& volume, const Camera& camera,
                    const DrawOptions& options, const DrawProgress& progress = {});
/// The same drawing, byte for byte, from a @a volume given up to it: once it knows which of
/// the grid's leaves its surface can reach, it lets go of those beyond the kernel's reach of
/// them (trimToSurfaceReach), so that the drawing's peak follows the surface rather than the
/// scan (issue 15: a scan's surface reaches a third to a half of its leaves). The grid is
/// trimmed in place: whatever else holds it holds the trimmed grid.
Drawing drawStrokes(const StrokeSet& strokes, Volume&& volume, const Camera& camera,
                    const DrawOptions& options, const DrawProgress& progress = {});

/// Douglas-Peucker on page position and width together: the indices of the points kept, so
/// that no dropped point is farther than @a tolerance from the kept polyline (width counted
/// as a third coordinate). The first and last points are always kept.
std::vector<std::size_t> simplifyPath(const std::vector<openvdb::Vec2d>& page,
                                      const std::vector<float>& widths, double tolerance);

}  // namespace vdbhatch
