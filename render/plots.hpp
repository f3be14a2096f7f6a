#pragma once
// Figures of a finished run, as PNG, drawn by gnuplot (pngcairo) from a generated script over the
// run folder's CSV files: the thesis's figures 6.1-6.7 for single-agent tracking scenes,
// 6.30-6.51 (snapshots) plus metrics over time for fleet scenes.
#include <filesystem>
#include <string>
#include <vector>

#include "scene/scene.hpp"

namespace shoal::render {

/// Environment variable naming the gnuplot binary (default "gnuplot" on PATH).
inline constexpr const char* kGnuplotEnv = "SHOAL_GNUPLOT";

/// Writes the run's plots into `run_dir` and returns the files written. Single-agent scenes
/// (navigation.enabled = false): plot_trajectory.png, plot_errors.png, plot_inputs.png from
/// agents.csv. Fleet scenes: plot_snapshots.png from agents.csv (skipped with a stderr note when
/// it is absent) and plot_metrics.png from metrics.csv. Every PNG is written as `.partial` and
/// renamed once gnuplot has succeeded. Throws RenderError (gnuplot missing or failing, a CSV
/// without the expected columns).
std::vector<std::filesystem::path> write_plots(const std::filesystem::path& run_dir, const sim::SceneParams& p);

}  // namespace shoal::render
