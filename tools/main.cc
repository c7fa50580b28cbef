// vdb_hatch: the converter. Subcommands read volumes, inspect them, and (as the toolkit
// grows) turn iso-surfaces into hatching strokes. Errors map to documented exit codes.
#include <iostream>

#include <vdbhatch/AtomicFile.h>
#include <vdbhatch/Error.h>

#include "Commands.h"

int main(int argc, char** argv) {
    using namespace vdbhatch;
    CLI::App app{"vdb_hatch: pen-and-ink hatching of iso-surfaces in volumes (OpenVDB, NRRD, raw)."
                 "\nExit codes: 0 ok, 2 usage, 3 bad input, 4 output not writable, 5 internal."};
    app.require_subcommand(1);
    app.set_version_flag("--version", "vdb_hatch 0.1.0");
    std::vector<std::pair<CLI::App*, cli::Runner>> commands;
    auto add = [&](const char* name, const char* help, cli::Runner (*make)(CLI::App&)) {
        CLI::App* sub = app.add_subcommand(name, help);
        commands.emplace_back(sub, make(*sub));
    };
    add("info", "list the grids of a .vdb file, or describe a NRRD/raw volume", cli::addInfoCommand);
    add("import", "convert a raw or NRRD volume into a float .vdb", cli::addImportCommand);
    add("make", "write an analytic test scene (sphere, torus, ...) as .vdb or .nrrd",
        cli::addMakeCommand);
    add("probe", "principal curvatures and directions at given points, as CSV",
        cli::addProbeCommand);
    add("stats", "build the statistics hierarchy and print its levels, ranges, memory, time",
        cli::addStatsCommand);
    add("hatch", "trace hatching strokes on an iso-surface into a stroke file (the main job)",
        cli::addHatchCommand);
    add("export", "write a stroke file as OBJ or PLY", cli::addExportCommand);
    add("seed", "place hatching seeds on an iso-surface (data-driven, deterministic), as CSV",
        cli::addSeedCommand);
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int rc = app.exit(e);
        return rc == 0 ? 0 : static_cast<int>(ErrorKind::Usage);
    }
    installInterruptCleanup();
    try {
        for (auto& [sub, run] : commands) {
            if (sub->parsed()) run();
        }
    } catch (const Error& e) {
        std::cerr << "vdb_hatch: " << e.what() << "\n";
        return e.exitCode();
    } catch (const std::exception& e) {
        std::cerr << "vdb_hatch: internal error: " << e.what() << "\n";
        return static_cast<int>(ErrorKind::Internal);
    }
    return 0;
}
