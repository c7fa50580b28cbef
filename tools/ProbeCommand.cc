#include <vdbhatch/Error.h>
#include <vdbhatch/geometry/KernelChoice.h>
#include <vdbhatch/geometry/Probe.h>
#include <vdbhatch/util/AtomicFile.h>
#include <vdbhatch/util/Path.h>

#include <iostream>
#include <memory>

#include "Commands.h"
#include "VolumeOptions.h"

namespace vdbhatch::cli {

namespace {

struct ProbeOptions {
    VolumeOptions volume;
    KernelOption kernel;
    std::string points;
    std::string output;
};

}  // namespace

Runner addProbeCommand(CLI::App& cmd) {
    auto o = std::make_shared<ProbeOptions>();
    o->volume.addTo(cmd);
    o->kernel.addTo(cmd, "chosen from the data");
    cmd.add_option("--points", o->points,
                   "world-space points: text 'x y z' one per line with '#' comments (- for "
                   "stdin), a NRRD of 3 x N values (.nrrd/.nhdr, teem-gprobe's -pi), or a NumPy "
                   ".npy of shape (N, 3)")
        ->required();
    cmd.add_option("-o,--output", o->output,
                   "output: .nrrd (16 x N doubles), .npy (N x 16 float64), anything else CSV "
                   "(default: CSV on stdout)");
    cmd.footer(
        "CSV columns: x,y,z,value,gx,gy,gz,k1,k2,e1x,e1y,e1z,e2x,e2y,e2z,flags\n"
        "k1: principal curvature of largest magnitude, e1 its direction; positive where the\n"
        "object is convex (sphere of radius r: +1/r). flags (bit set): 1 no gradient (no\n"
        "normal), 2 umbilic (k1 ~ k2, directions arbitrary), 4 flat (|k1| < 1e-3/voxel),\n"
        "8 non-finite derivatives. Never NaN: undefined values are written as 0.\n"
        "The NRRD and .npy tables hold the same 16 columns, flags as a double; NRRD names them\n"
        "in its key/value pair columns:=. A NRRD table needs at least one point.");
    return [o] {
        o->kernel.parse();  // a bad name fails before any work
        if (!o->output.empty()) {
            checkOutputPath(o->output, o->volume.path);
            // The points are an input too (issue 18, row 5).
            if (o->points != "-" && sameFile(o->output, o->points)) {
                throw usageError(o->output +
                                 ": output would overwrite the --points file; "
                                 "choose another name");
            }
        }
        const ProbeFormat format = o->output.empty() ? ProbeFormat::Csv : probeFormatFor(o->output);
        const std::vector<openvdb::Vec3d> points =
            o->points == "-" ? readPoints(std::cin, "stdin") : readPointFile(o->points);
        if (points.empty() && format == ProbeFormat::Nrrd) {
            throw inputError(o->points +
                             ": no points, and a NRRD table cannot be empty; "
                             "write .csv or .npy");
        }
        const Volume volume = o->volume.load();
        const KernelSpec kernel = o->kernel.resolve(volume, defaultKernel);
        const ProbeTable table = probeTable(volume, kernel, points);
        writeOutput(o->output, o->volume.path,
                    [&](std::ostream& out) { writeProbe(out, table, format); });
        std::cerr << "probed " << table.rows << " points with kernel " << kernel.name() << "\n";
    };
}

}  // namespace vdbhatch::cli
