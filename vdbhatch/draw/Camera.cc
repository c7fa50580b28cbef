#include <vdbhatch/Error.h>
#include <vdbhatch/draw/Camera.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <glm/gtc/matrix_transform.hpp>

namespace vdbhatch {

namespace {

glm::dvec3 toEye(const Camera& c) {
    const double az = glm::radians(c.azimuth);
    const double el = glm::radians(std::clamp(c.elevation, -89.0, 89.0));
    return {std::sin(az) * std::cos(el), -std::cos(az) * std::cos(el), std::sin(el)};
}

double distance(const Camera& c) {
    return c.radius / std::sin(0.5 * glm::radians(c.fovDegrees)) / std::max(1e-6, c.zoom);
}

/// Right and up of the view plane.
void basis(const Camera& c, glm::dvec3& right, glm::dvec3& up) {
    const glm::dvec3 forward = -toEye(c);
    right = glm::normalize(glm::cross(forward, glm::dvec3(0, 0, 1)));
    up = glm::cross(right, forward);
}

}  // namespace

glm::dvec3 Camera::target() const {
    glm::dvec3 right, up;
    basis(*this, right, up);
    return centre + radius * (pan.x * right + pan.y * up);
}

glm::dvec3 Camera::eye() const { return target() + distance(*this) * toEye(*this); }

glm::dmat4 Camera::view() const { return glm::lookAt(eye(), target(), glm::dvec3(0, 0, 1)); }

glm::dmat4 Camera::projection(double aspect) const {
    const double d = distance(*this);
    // Near and far planes hug the bounding sphere, for depth precision.
    const double nearPlane = std::max(1e-3 * d, d - 1.5 * radius);
    const double farPlane = d + 1.5 * radius;
    return glm::perspective(glm::radians(fovDegrees), aspect, nearPlane, farPlane);
}

Camera frameGrid(const openvdb::FloatGrid& grid) {
    openvdb::CoordBBox box = grid.evalActiveVoxelBoundingBox();
    if (box.empty()) box = openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(0));
    const openvdb::Vec3d a = grid.indexToWorld(box.min().asVec3d());
    const openvdb::Vec3d b = grid.indexToWorld(box.max().asVec3d());
    Camera c;
    c.centre = glm::dvec3(0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2]));
    c.radius = std::max(1e-9, 0.5 * (b - a).length());
    return c;
}

void checkOrbit(double azimuth, double elevation, double zoom) {
    if (!(zoom > 0.0) || !std::isfinite(zoom)) throw usageError("--zoom must be positive");
    if (!std::isfinite(azimuth) || !std::isfinite(elevation)) {
        throw usageError("--azimuth and --elevation must be finite");
    }
}

Camera orbitCamera(const openvdb::FloatGrid& grid, double azimuth, double elevation, double zoom) {
    checkOrbit(azimuth, elevation, zoom);
    Camera c = frameGrid(grid);
    c.azimuth = azimuth;
    c.elevation = elevation;
    c.zoom = zoom;
    return c;
}

void parseImageSize(const std::string& s, int& w, int& h) {
    char rest = 0;
    if (std::sscanf(s.c_str(), "%dx%d%c", &w, &h, &rest) != 2 || w < 16 || h < 16 || w > 16384 ||
        h > 16384) {
        throw usageError("--size must be WxH with sides from 16 to 16384, not '" + s + "'");
    }
}

}  // namespace vdbhatch
