#include <vdbhatch/Error.h>
#include <vdbhatch/geometry/Shapes.h>
#include <vdbhatch/io/Nrrd.h>
#include <vdbhatch/io/VolumeFile.h>
#include <vdbhatch/util/Path.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <memory>

#include "Commands.h"

namespace vdbhatch::cli {

namespace {

/// The largest size, in voxels, that make accepts.
constexpr double kLargestVoxels = 1e5;

struct MakeOptions {
    std::string shape;
    std::string output;
    std::string form = "levelset";
    std::vector<double> spacing;
    std::vector<double> center;
    /// Sizes left at kUnset keep the shape's defaults.
    static constexpr double kUnset = -std::numeric_limits<double>::max();
    double radius = kUnset, major = kUnset, minor = kUnset, blur = 1.0, halfWidth = 3.0;
    std::vector<double> axes;
};

}  // namespace

Runner addMakeCommand(CLI::App& cmd) {
    auto o = std::make_shared<MakeOptions>();
    std::string shapes;
    for (const auto& n : Shape::names()) shapes += (shapes.empty() ? "" : "|") + n;
    cmd.add_option("SHAPE", o->shape, shapes)->required();
    cmd.add_option("-o,--output", o->output, "output file: .vdb or .nrrd")->required();
    cmd.add_option("--form", o->form,
                   "levelset (float signed distance, narrow band) or density8 (8-bit ramp, "
                   "object where value > 127.5)")
        ->capture_default_str();
    cmd.add_option("--spacing", o->spacing, "voxel size sx sy sz (world units, default 1 1 1)")
        ->expected(3);
    cmd.add_option("--center", o->center, "shape centre x y z (world, default 0 0 0)")->expected(3);
    cmd.add_option("--radius", o->radius, "sphere/cylinder radius (default 20)");
    cmd.add_option("--major", o->major, "torus major radius R (default 30)");
    cmd.add_option("--minor", o->minor, "torus tube radius r (default 12)");
    cmd.add_option("--axes", o->axes, "ellipsoid semi-axes / saddle a b c")->expected(3);
    cmd.add_option("--blur", o->blur, "density8: edge blur sigma in voxels")->capture_default_str();
    cmd.add_option("--half-width", o->halfWidth, "levelset: band half-width in voxels")
        ->capture_default_str();
    return [o] {
        Shape shape = Shape::parse(o->shape);
        ShapeGridOptions g;
        if (!o->spacing.empty()) {
            g.voxelSize = openvdb::Vec3d(o->spacing[0], o->spacing[1], o->spacing[2]);
            for (int a = 0; a < 3; ++a) {
                if (!(std::isfinite(g.voxelSize[a]) && g.voxelSize[a] > 0))
                    throw usageError("--spacing must be positive numbers");
            }
        }
        // A size given must be a size: NaN, 0 or -5 used to give the default shape silently,
        // and one of a billion voxels overflowed the grid's coordinates.
        const double voxel = std::min({g.voxelSize[0], g.voxelSize[1], g.voxelSize[2]});
        const auto size = [&](double given, double& into, const std::string& name) {
            if (given == MakeOptions::kUnset) return;
            if (!(std::isfinite(given) && given > 0.0))
                throw usageError(name + " must be a positive number");
            if (given / voxel > kLargestVoxels)
                throw usageError(name + " spans more than 100000 voxels; give a larger --spacing");
            into = given;
        };
        size(o->radius, shape.radius, "--radius");
        size(o->major, shape.major, "--major");
        size(o->minor, shape.minor, "--minor");
        if (!o->axes.empty()) {
            for (int a = 0; a < 3; ++a) size(o->axes[std::size_t(a)], shape.axes[a], "--axes");
        }
        if (!o->center.empty())
            shape.center = openvdb::Vec3d(o->center[0], o->center[1], o->center[2]);
        g.blur = o->blur;
        g.halfWidth = o->halfWidth;
        if (!(g.blur > 0) || !(g.halfWidth >= 1)) {
            throw usageError("--blur must be positive and --half-width at least 1");
        }
        openvdb::FloatGrid::Ptr grid;
        if (o->form == "levelset") {
            grid = makeLevelSet(shape, g);
        } else if (o->form == "density8") {
            grid = makeDensity8(shape, g);
        } else {
            throw usageError("--form must be levelset or density8, not '" + o->form + "'");
        }
        if (hasExtension(o->output, ".nrrd")) {
            writeNrrd(o->output, denseFromGrid(*grid), o->form == "density8");
        } else if (hasExtension(o->output, ".vdb")) {
            writeVdb(o->output, grid);
        } else {
            throw usageError(o->output + ": output must end in .vdb or .nrrd");
        }
        std::cerr << "wrote " << o->output << ": " << shape.name() << " as " << o->form << ", "
                  << grid->activeVoxelCount() << " active voxels\n";
    };
}

}  // namespace vdbhatch::cli
