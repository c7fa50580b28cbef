#include "App.h"

#include <vdbhatch/Version.h>

namespace vdbhatch::cli {

void App::run() {
    for (auto& [sub, runner] : commands) {
        if (sub->parsed()) runner();
    }
}

std::unique_ptr<App> makeApp() {
    auto a = std::make_unique<App>();
    CLI::App& app = a->app;
    app.require_subcommand(1);
    app.set_version_flag("--version", std::string("vdb_hatch ") + kVersion);
    auto add = [&](const char* name, const char* help, Runner (*make)(CLI::App&)) {
        CLI::App* sub = app.add_subcommand(name, help);
        a->commands.emplace_back(sub, make(*sub));
    };
    add("info", "list the grids of a .vdb file, or describe a NRRD/raw volume", addInfoCommand);
    add("import", "convert a raw or NRRD volume into a float .vdb", addImportCommand);
    add("make", "write an analytic test scene (sphere, torus, ...) as .vdb or .nrrd",
        addMakeCommand);
    add("hatch", "trace hatching strokes on an iso-surface into a stroke file (the main job)",
        addHatchCommand);
    add("export", "write a stroke file as OBJ or PLY", addExportCommand);
    add("draw", "draw a stroke file as SVG, PDF or PNG line art, hidden lines removed",
        addDrawCommand);
    add("probe", "principal curvatures and directions at given points, as CSV", addProbeCommand);
    add("stats", "build the statistics hierarchy and print its levels, ranges, memory, time",
        addStatsCommand);
    add("seed", "place hatching seeds on an iso-surface (data-driven, deterministic), as CSV",
        addSeedCommand);
    return a;
}

}  // namespace vdbhatch::cli
