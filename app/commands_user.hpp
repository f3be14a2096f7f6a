#pragma once
// The commands that work on finished runs and scene files: plot, render, new, scenes.
#include <CLI/CLI.hpp>

namespace shoal::app {

/// Adds `plot`, `render`, `new` and `scenes` to the command line. Each does its work in its
/// CLI11 callback (during parse) and throws sim::SceneError for bad input (exit 2) or
/// std::runtime_error for a failure on the way (exit 1).
void add_user_commands(CLI::App& app);

/// Whether the parsed command line chose one of those commands (its work is then done).
bool is_user_command(const CLI::App& app);

}  // namespace shoal::app
