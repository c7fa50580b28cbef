/// @file App.h
/// @brief The `vdb_hatch` command line: every subcommand registered on one CLI11 app, built in
/// one place so the program and the argument-parser fuzz target parse exactly the same way.
#pragma once

#include <CLI/CLI.hpp>
#include <memory>
#include <utility>
#include <vector>

#include "Commands.h"

namespace vdbhatch::cli {

struct App {
    CLI::App app{
        "vdb_hatch: pen-and-ink hatching of iso-surfaces in volumes (OpenVDB, NRRD, raw)."
        "\nExit codes: 0 ok, 2 usage, 3 bad input, 4 output not writable, 5 internal."};
    std::vector<std::pair<CLI::App*, Runner>> commands;

    /// Runs the subcommand that was parsed.
    void run();
};

/// The app with every subcommand and option; parse, then run().
std::unique_ptr<App> makeApp();

}  // namespace vdbhatch::cli
