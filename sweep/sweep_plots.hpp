#pragma once
// Figures of a sweep: one PNG per summary metric, its mean and 95% interval over seeds at each
// parameter point, drawn by gnuplot (pngcairo) like render/plots.cpp.
#include <filesystem>
#include <vector>

#include "sweep/sweep_plan.hpp"
#include "sweep/sweep_summary.hpp"

namespace shoal::render {

/// Writes `<dir>/plot_<metric>.png` for every metric of sim::kSweepMetrics that has a value at
/// some point, and returns the files written. x is the first varied key when it is a number (one
/// curve per combination of the other varied keys), else the point index labelled with its
/// values. Every PNG is written as `.partial` and renamed once gnuplot has succeeded. Throws
/// RenderError (gnuplot missing or failing, folder not writable).
std::vector<std::filesystem::path> write_sweep_plots(const std::filesystem::path& dir, const sim::SweepPlan& plan,
                                                     const std::vector<sim::PointSummary>& points);

}  // namespace shoal::render
