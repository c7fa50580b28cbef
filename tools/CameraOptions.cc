#include "CameraOptions.h"

namespace vdbhatch::cli {

void CameraOptions::addTo(CLI::App& cmd) {
    cmd.add_option("--azimuth", given.azimuth,
                   "degrees about the up vector; 0 puts the eye on the -y side, looking along +y")
        ->capture_default_str();
    cmd.add_option("--elevation", given.elevation,
                   "degrees above the plane normal to the up vector, over the full circle (90 "
                   "looks straight down; past it the eye comes over the top)")
        ->capture_default_str();
    cmd.add_option("--roll", given.roll,
                   "degrees the picture turns about the view axis, counterclockwise")
        ->capture_default_str();
    cmd.add_option("--zoom", given.zoom, "1 fits the framed box's bounding sphere")
        ->capture_default_str();
    cmd.add_option("--pan", pan,
                   "DX DY: the view moves right by DX of its width and up by DY of its height "
                   "(the picture slides the other way)")
        ->expected(2);
    cmd.add_option("--up", up, "X Y Z: the world's up vector (default 0 0 1)")->expected(3);
    cmd.add_option("--frame", frame,
                   "what zoom 1 fits: surface (the iso-surface's box) or active (the active "
                   "voxels' box)")
        ->capture_default_str();
}

CameraRequest CameraOptions::request() const {
    CameraRequest r = given;
    if (pan.size() == 2) r.pan = glm::dvec2(pan[0], pan[1]);
    if (up.size() == 3) r.up = glm::dvec3(up[0], up[1], up[2]);
    r.framing = parseFraming(frame);
    r.check();
    return r;
}

}  // namespace vdbhatch::cli
