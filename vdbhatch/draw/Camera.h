/// @file Camera.h
/// @brief The orbit camera the viewer, headless renders and vector drawings share, so that
/// the same --azimuth, --elevation, --roll, --up, --pan and --zoom give the same picture
/// everywhere (docs/VIEWER.md, "Camera").
#pragma once

#include <openvdb/openvdb.h>

#include <glm/glm.hpp>
#include <string>

namespace vdbhatch {

/// Orbits the centre of a bounding sphere on a perspective view with a 30-degree vertical
/// field; zoom 1 fits the sphere in the view.
///
/// The world's up vector (+z by default) is the orbit's axis. Azimuth turns the eye about it
/// and elevation raises the eye above the plane normal to it, over the full circle: at 90
/// the eye looks straight down, past 90 it comes over the top and sees the object upside
/// down. Azimuth 0 puts the eye on the side of -y projected onto that plane (for up +z: the
/// -y side, looking along +y; for up +y, where -y is the axis itself: the +z side, as in a
/// y-up scene's front view). Roll turns the picture about the view axis, counterclockwise
/// for positive degrees. Pan slides the picture across the page, in fractions of its width
/// and height, without moving the eye (a shift of the lens).
struct Camera {
    glm::dvec3 centre{0.0};
    double radius = 1.0;
    glm::dvec3 up{0.0, 0.0, 1.0};  ///< the world's up: unit length
    double azimuth = 30.0;         ///< degrees about up
    double elevation = 20.0;       ///< degrees above the plane normal to up
    double roll = 0.0;             ///< degrees, the picture counterclockwise
    double zoom = 1.0;
    glm::dvec2 pan{0.0};  ///< the view moves right and up by these fractions of its size
    double fovDegrees = 30.0;

    glm::dvec3 eye() const;
    glm::dvec3 target() const { return centre; }
    /// The picture's right and up directions in world space (unit, orthogonal to the view).
    glm::dvec3 pageRight() const;
    glm::dvec3 pageUp() const;
    glm::dmat4 view() const;
    glm::dmat4 projection(double aspect) const;
    glm::dmat4 viewProjection(double aspect) const { return projection(aspect) * view(); }
};

/// The camera at its default angles framing the world box @a bounds (its bounding sphere);
/// one unit at the origin for an empty box.
Camera frameBounds(const openvdb::BBoxd& bounds);

/// The camera at its default angles framing @a grid's active voxels (the world box of their
/// index box's corners); one voxel at the origin for an empty grid.
Camera frameGrid(const openvdb::FloatGrid& grid);

/// What to frame: the iso-surface's box (isoSurfaceVoxels; the active box when the surface
/// crosses no voxel edge), or the active voxels' box.
enum class Framing { Surface, Active };

/// Parses "surface" or "active"; throws a usage Error naming --frame otherwise.
Framing parseFraming(const std::string& name);

/// What a user asks of the camera: --azimuth, --elevation, --roll, --zoom, --pan, --up and
/// --frame, with the same defaults in every tool.
struct CameraRequest {
    double azimuth = 30.0, elevation = 20.0, roll = 0.0, zoom = 1.0;
    glm::dvec2 pan{0.0};
    glm::dvec3 up{0.0, 0.0, 1.0};  ///< need not be unit length; not zero
    Framing framing = Framing::Surface;

    /// The defaults turned to @a azimuth and @a elevation and zoomed by @a zoom.
    static CameraRequest orbit(double azimuth, double elevation, double zoom = 1.0);
    /// Throws a usage Error for a zoom that is not positive, a zero or non-finite up vector,
    /// or angles or pans that are not finite, so that the tools refuse them before any work.
    void check() const;
    /// The command-line options that give this request, for the window to show and copy:
    /// "--azimuth 30 --elevation 20 ...", every value written so that it reads back exactly.
    std::string arguments() const;
};

/// The camera @a request asks for, framing @a grid's @a iso surface (or its active voxels).
/// Checks the request first.
Camera aimCamera(const openvdb::FloatGrid& grid, double iso, const CameraRequest& request);

/// The request that gives @a camera again on the same grid and iso-value (its angles, zoom,
/// pan and up; the framing named by @a framing).
CameraRequest requestFor(const Camera& camera, Framing framing);

/// Parses --size WxH (sides 16 to 16384); throws a usage Error otherwise.
void parseImageSize(const std::string& size, int& width, int& height);

}  // namespace vdbhatch
