#include "Camera.h"

#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>
#include <cmath>

namespace vdbhatch::view {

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

}  // namespace vdbhatch::view
