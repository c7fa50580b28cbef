// `vdb_hatch export`: a stroke file as OBJ, PLY or VTK PolyData (.vtp) for other tools.
#include <vdbhatch/Error.h>
#include <vdbhatch/trace/StrokeExport.h>
#include <vdbhatch/trace/StrokeFile.h>
#include <vdbhatch/util/AtomicFile.h>
#include <vdbhatch/util/Path.h>

#include <iostream>
#include <memory>

#include "Commands.h"
#include "VolumeOptions.h"

namespace vdbhatch::cli {

namespace {

struct ExportCommandOptions {
    std::string input, output, format;
};

}  // namespace

Runner addExportCommand(CLI::App& cmd) {
    auto o = std::make_shared<ExportCommandOptions>();
    cmd.add_option("STROKES", o->input, "stroke file written by `vdb_hatch hatch`")->required();
    cmd.add_option("-o,--output", o->output,
                   "output file: .obj, .ply or .vtp (VTK XML PolyData, for ParaView)")
        ->required();
    cmd.add_option("--format", o->format, "obj, ply or vtp (default: from the output's extension)");
    return [o] {
        std::string format = o->format;
        if (format.empty()) {
            if (hasExtension(o->output, ".obj"))
                format = "obj";
            else if (hasExtension(o->output, ".ply"))
                format = "ply";
            else if (hasExtension(o->output, ".vtp"))
                format = "vtp";
            else
                throw usageError("cannot tell the format of '" + o->output +
                                 "' from its extension: use .obj, .ply or .vtp, or --format");
        }
        if (format != "obj" && format != "ply" && format != "vtp") {
            throw usageError("--format must be obj, ply or vtp, not '" + format + "'");
        }
        checkOutputPath(o->output, o->input);
        const StrokeSet set = readStrokeFile(o->input);
        writeOutput(o->output, o->input, [&](std::ostream& out) {
            if (format == "obj")
                writeObj(out, set);
            else if (format == "ply")
                writePly(out, set);
            else
                writeVtp(out, set);
        });
        std::cerr << set.strokes.size() << " strokes, " << set.positions.size() << " points -> "
                  << o->output << "\n";
    };
}

}  // namespace vdbhatch::cli
