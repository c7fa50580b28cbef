/// @file CameraOptions.h
/// @brief The camera options `vdb_hatch draw` and `vdb_hatch_view` share, with one meaning
/// and one set of messages (draw/Camera.h says what each does).
#pragma once

#include <vdbhatch/draw/Camera.h>

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

namespace vdbhatch::cli {

struct CameraOptions {
    CameraRequest given;
    std::vector<double> pan, up;
    std::string frame = "surface";

    /// Adds --azimuth, --elevation, --roll, --zoom, --pan, --up and --frame to @a cmd.
    void addTo(CLI::App& cmd);
    /// The request the options make, checked: throws a usage Error for a bad one.
    CameraRequest request() const;
};

}  // namespace vdbhatch::cli
