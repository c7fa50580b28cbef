/// @file Camera.h
/// @brief The orbit camera the viewer, headless renders and vector drawings share, so the
/// same --azimuth/--elevation/--zoom give the same picture everywhere.
#pragma once

#include <openvdb/openvdb.h>

#include <glm/glm.hpp>
#include <string>

namespace vdbhatch {

/// Orbits the centre of a bounding sphere. World z is up; azimuth turns about z (0 puts the
/// eye on the -y side, looking along +y), elevation raises the eye towards +z; perspective
/// with a 30-degree vertical field of view; zoom 1 fits the sphere in the view.
struct Camera {
    glm::dvec3 centre{0.0};
    double radius = 1.0;
    double azimuth = 30.0;    ///< degrees
    double elevation = 20.0;  ///< degrees, clamped to (-89, 89)
    double zoom = 1.0;
    glm::dvec2 pan{0.0};  ///< in units of the radius, in the view plane
    double fovDegrees = 30.0;

    glm::dvec3 eye() const;
    glm::dvec3 target() const;
    glm::dmat4 view() const;
    glm::dmat4 projection(double aspect) const;
    glm::dmat4 viewProjection(double aspect) const { return projection(aspect) * view(); }
};

/// The camera at its default angles framing @a grid's active voxels (their index box's
/// corners in world space); one voxel at the origin for an empty grid.
Camera frameGrid(const openvdb::FloatGrid& grid);

/// Throws a usage Error for a zoom that is not positive or angles that are not finite, so
/// the tools refuse them before any work.
void checkOrbit(double azimuth, double elevation, double zoom);

/// frameGrid() turned to @a azimuth and @a elevation (degrees) and zoomed by @a zoom: what
/// --azimuth, --elevation and --zoom mean in every tool. Checks them with checkOrbit().
Camera orbitCamera(const openvdb::FloatGrid& grid, double azimuth, double elevation, double zoom);

/// Parses --size WxH (sides 16 to 16384); throws a usage Error otherwise.
void parseImageSize(const std::string& size, int& width, int& height);

}  // namespace vdbhatch
