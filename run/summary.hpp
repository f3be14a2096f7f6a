#pragma once
// What a run says on the terminal: the progress while it runs (stderr) and the summary lines
// when it has ended (stdout).
#include <string>
#include <vector>

#include "run/run.hpp"
#include "scene/scene.hpp"

namespace shoal::sim {

/// Lines summarising a run for the terminal.
std::vector<std::string> summary_lines(const Scene& scene, const RunResult& r);

/// Progress on stderr: a bar with the ETA on a terminal, a plain line every 10 % otherwise;
/// nothing when `quiet`.
ProgressFn terminal_progress(bool quiet);

}  // namespace shoal::sim
