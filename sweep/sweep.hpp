#pragma once
// `shoal sweep PLAN.toml`: runs the members of a sweep plan (sweep/sweep_plan.hpp), each as a child
// `shoal run` process, on this machine (--jobs N at once) or spread over MPI ranks (mpirun), and
// writes runs.csv, summary.csv and the plots (docs/sweeps.md).
#include <CLI/CLI.hpp>

namespace shoal::app {

/// Adds the `sweep` subcommand to `app`. Its callback runs the whole sweep when the command line
/// names it, then ends the process with the sweep's exit code (0: every member complete; 1: a
/// member failed or was killed; 2: the plan or the folder was refused; 130/143: interrupted).
CLI::App* add_sweep_command(CLI::App& app);

}  // namespace shoal::app
