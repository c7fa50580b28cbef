/// @file Commands.h
/// @brief The subcommands of `vdb_hatch`: each registers its options on the app and returns
/// the function that runs it after parsing.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>

namespace vdbhatch::cli {

using Runner = std::function<void()>;

Runner addInfoCommand(CLI::App& app);
Runner addImportCommand(CLI::App& app);
Runner addMakeCommand(CLI::App& app);
Runner addProbeCommand(CLI::App& app);
Runner addStatsCommand(CLI::App& app);
Runner addSeedCommand(CLI::App& app);
Runner addHatchCommand(CLI::App& app);
Runner addExportCommand(CLI::App& app);
Runner addDrawCommand(CLI::App& app);

}  // namespace vdbhatch::cli
