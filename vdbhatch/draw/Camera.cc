#include <vdbhatch/Error.h>
#include <vdbhatch/draw/Camera.h>
#include <vdbhatch/geometry/SurfaceBounds.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <glm/gtc/matrix_transform.hpp>

namespace vdbhatch {

namespace {

/// The orbit's frame: unit vectors towards the eye at azimuth 0 and 90 on the plane normal to
/// up. "Forward" at azimuth 0 is +y projected onto that plane; where up is along y that
/// projection vanishes, and its limit there is -z for up +y and +z for up -y.
void orbitFrame(const glm::dvec3& up, glm::dvec3& towardsEye0, glm::dvec3& towardsEye90) {
    glm::dvec3 forward = glm::dvec3(0, 1, 0) - up.y * up;
    if (glm::length(forward) < 1e-9) forward = glm::dvec3(0, 0, up.y > 0 ? -1 : 1);
    forward = glm::normalize(forward);
    towardsEye0 = -forward;
    towardsEye90 = glm::cross(forward, up);  // for up +z: +x
}

/// Unit vector from the centre to the eye, and the picture's up before the roll.
void orbit(const Camera& c, glm::dvec3& towardsEye, glm::dvec3& pictureUp) {
    glm::dvec3 a0, a90;
    orbitFrame(c.up, a0, a90);
    const double az = glm::radians(c.azimuth), el = glm::radians(c.elevation);
    const glm::dvec3 level = std::cos(az) * a0 + std::sin(az) * a90;
    towardsEye = std::cos(el) * level + std::sin(el) * c.up;
    pictureUp = -std::sin(el) * level + std::cos(el) * c.up;  // d(towardsEye)/d(elevation)
}

double distance(const Camera& c) {
    return c.radius / std::sin(0.5 * glm::radians(c.fovDegrees)) / std::max(1e-6, c.zoom);
}

/// Shortest decimal text that reads back as @a v.
std::string shortest(double v) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof(buf), v);
    return std::string(buf, r.ptr);
}

}  // namespace

glm::dvec3 Camera::eye() const {
    glm::dvec3 towardsEye, pictureUp;
    orbit(*this, towardsEye, pictureUp);
    return centre + distance(*this) * towardsEye;
}

glm::dvec3 Camera::pageUp() const {
    glm::dvec3 towardsEye, pictureUp;
    orbit(*this, towardsEye, pictureUp);
    const glm::dvec3 right = glm::cross(-towardsEye, pictureUp);
    // The picture turns counterclockwise when its up turns towards its right.
    const double r = glm::radians(roll);
    return std::cos(r) * pictureUp + std::sin(r) * right;
}

glm::dvec3 Camera::pageRight() const {
    return glm::normalize(glm::cross(centre - eye(), pageUp()));
}

glm::dmat4 Camera::view() const { return glm::lookAt(eye(), centre, pageUp()); }

glm::dmat4 Camera::projection(double aspect) const {
    const double d = distance(*this);
    // Near and far planes hug the bounding sphere, for depth precision.
    const double nearPlane = std::max(1e-3 * d, d - 1.5 * radius);
    const double farPlane = d + 1.5 * radius;
    // The pan shifts the picture after projection: the page spans 2 in clip space.
    const glm::dmat4 shift =
        glm::translate(glm::dmat4(1.0), glm::dvec3(-2.0 * pan.x, -2.0 * pan.y, 0.0));
    return shift * glm::perspective(glm::radians(fovDegrees), aspect, nearPlane, farPlane);
}

Camera frameBounds(const openvdb::BBoxd& bounds) {
    Camera c;
    if (bounds.empty()) return c;
    const openvdb::Vec3d a = bounds.min(), b = bounds.max();
    c.centre = glm::dvec3(0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2]));
    c.radius = std::max(1e-9 * std::max(1.0, glm::length(c.centre)), 0.5 * (b - a).length());
    return c;
}

Camera frameGrid(const openvdb::FloatGrid& grid) {
    openvdb::CoordBBox box = grid.evalActiveVoxelBoundingBox();
    if (box.empty()) box = openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(0));
    const openvdb::BBoxd world = worldBounds(grid, box);
    Camera c = frameBounds(world);
    // One voxel: its size, so that it is seen at all.
    if (box.volume() == 1) c.radius = 0.5 * grid.voxelSize().length();
    return c;
}

Framing parseFraming(const std::string& name) {
    if (name == "surface") return Framing::Surface;
    if (name == "active") return Framing::Active;
    throw usageError("--frame must be surface or active, not '" + name + "'");
}

CameraRequest CameraRequest::orbit(double azimuth, double elevation, double zoom) {
    CameraRequest r;
    r.azimuth = azimuth;
    r.elevation = elevation;
    r.zoom = zoom;
    return r;
}

void CameraRequest::check() const {
    if (!(zoom > 0.0) || !std::isfinite(zoom)) throw usageError("--zoom must be positive");
    if (!std::isfinite(azimuth) || !std::isfinite(elevation) || !std::isfinite(roll)) {
        throw usageError("--azimuth, --elevation and --roll must be finite");
    }
    if (!std::isfinite(pan.x) || !std::isfinite(pan.y)) throw usageError("--pan must be finite");
    const double n = glm::length(up);
    if (!std::isfinite(n) || !(n > 1e-12)) {
        throw usageError("--up must be a finite vector that is not zero");
    }
}

std::string CameraRequest::arguments() const {
    std::string s = "--azimuth " + shortest(azimuth) + " --elevation " + shortest(elevation);
    if (roll != 0.0) s += " --roll " + shortest(roll);
    s += " --zoom " + shortest(zoom);
    if (pan != glm::dvec2(0.0)) s += " --pan " + shortest(pan.x) + " " + shortest(pan.y);
    if (up != glm::dvec3(0, 0, 1)) {
        s += " --up " + shortest(up.x) + " " + shortest(up.y) + " " + shortest(up.z);
    }
    if (framing == Framing::Active) s += " --frame active";
    return s;
}

Camera aimCamera(const openvdb::FloatGrid& grid, double iso, const CameraRequest& r) {
    r.check();
    Camera c = frameGrid(grid);
    if (r.framing == Framing::Surface) {
        const openvdb::CoordBBox surface = isoSurfaceVoxels(grid, iso);
        if (!surface.empty()) c = frameBounds(worldBounds(grid, surface));
    }
    c.up = glm::normalize(r.up);
    c.azimuth = r.azimuth;
    c.elevation = r.elevation;
    c.roll = r.roll;
    c.zoom = r.zoom;
    c.pan = r.pan;
    return c;
}

CameraRequest requestFor(const Camera& c, Framing framing) {
    CameraRequest r;
    r.azimuth = c.azimuth;
    r.elevation = c.elevation;
    r.roll = c.roll;
    r.zoom = c.zoom;
    r.pan = c.pan;
    r.up = c.up;
    r.framing = framing;
    return r;
}

void parseImageSize(const std::string& s, int& w, int& h) {
    char rest = 0;
    if (std::sscanf(s.c_str(), "%dx%d%c", &w, &h, &rest) != 2 || w < 16 || h < 16 || w > 16384 ||
        h > 16384) {
        throw usageError("--size must be WxH with sides from 16 to 16384, not '" + s + "'");
    }
}

}  // namespace vdbhatch
