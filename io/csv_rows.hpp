#pragma once
// The CSV outputs' rows, each column as the output schema (sim/output_schema.hpp) lists it:
// agents.csv (a TrajectoryWriter, made by make_trajectory_writer), predator.csv and metrics.csv
// (whose files RunOutputs keeps, run/run_outputs.cpp).
#include <cstdint>
#include <filesystem>
#include <memory>

#include "core/output.hpp"
#include "io/trajectory_writer.hpp"
#include "sim/fleet_state.hpp"
#include "sim/metrics.hpp"

namespace shoal::sim {

/// agents.csv in `dir` (with the estimate columns when `estimates`), new or continued.
std::unique_ptr<TrajectoryWriter> make_csv_trajectory(const std::filesystem::path& dir, bool estimates,
                                                      const TrajectoryResume* resume);

/// Appends predator.csv's row of the instant (step, t) of predator `q`.
void write_predator_row(CsvWriter& w, std::int64_t step, double t, const PredatorState& q);

/// Appends metrics.csv's row `m`.
void write_metrics_row(CsvWriter& w, const StepMetrics& m);

}  // namespace shoal::sim
