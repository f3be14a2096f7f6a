#pragma once
// What a sweep reports: each member's summary metrics, computed from its metrics.csv (not from
// run.json), as rows of runs.csv, and their mean and 95% interval over seeds per parameter point
// as summary.csv (format: docs/sweeps.md).
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "sweep/sweep_plan.hpp"

namespace shoal::sim {

/// Names of the summary metrics, the columns of runs.csv after the member's status, in order.
/// steps: the last row's step (navigation steps completed); reach_time: first t with reach_fraction >= 0.9, s;
/// captures: at the end; min_separation, min_predator_dist: minima over the run, m; final_*: the last row's value;
/// max_components: maximum over the run. Minima, maxima and the reach time are taken over the rows
/// metrics.csv holds (every navigation step, or every metrics.every steps where that key exists).
inline constexpr std::array<std::string_view, 13> kSweepMetrics = {"steps",
                                                                   "reach_time",
                                                                   "captures",
                                                                   "min_separation",
                                                                   "min_predator_dist",
                                                                   "final_reach_fraction",
                                                                   "final_centroid_dist",
                                                                   "final_polarization",
                                                                   "final_spacing_error",
                                                                   "max_components",
                                                                   "final_rms_zx",
                                                                   "final_rms_zy",
                                                                   "final_rms_ztheta"};

/// The summary metrics of one run from its metrics.csv, in kSweepMetrics order (NaN where a metric
/// has no value: no pair within range, no predator, food never reached). Throws OutputError
/// naming the file when it is missing, has no rows or lacks a column.
std::vector<double> member_metrics(const std::filesystem::path& metrics_csv);

/// How a member of a sweep ended, as runs.csv records it.
struct MemberRecord {
  std::string status = "not_started";  ///< complete, failed, interrupted, killed or not_started
  int exit_code = -1;                  ///< the member process's exit code (-1: not run by this sweep)
  double wall_seconds = 0;             ///< wall time of the member's run (all its parts), s; NaN unknown
  std::string error;                   ///< one line (failed, killed)
  std::vector<double> metrics;         ///< kSweepMetrics, only for complete members
};

/// Two-sided 95% quantile of Student's t with `df` degrees of freedom (df >= 1).
double student_t975(std::int64_t df);

/// Count, mean and 95% interval of one metric over the complete members of a point (NaN where
/// there is no value; the interval needs two).
struct MetricSummary {
  std::int64_t n = 0;
  double mean = 0, lo = 0, hi = 0;
};

/// One parameter point of a sweep summarised over its seeds.
struct PointSummary {
  std::int64_t point = 0;              ///< index of the point
  const SweepMember* first = nullptr;  ///< its first member (the varied values)
  std::int64_t members = 0, complete = 0;
  std::vector<MetricSummary> metrics;  ///< kSweepMetrics order
};

/// Every point of the plan summarised; sums run in seed order, so the result does not depend on
/// the order the members finished in. `records` holds one record per member, by index.
std::vector<PointSummary> summarize(const SweepPlan& plan, const std::vector<MemberRecord>& records);

/// runs.csv: member, folder, every varied key, seed, status, exit_code, wall_s, the metrics, error.
std::string runs_csv(const SweepPlan& plan, const std::vector<MemberRecord>& records);

/// summary.csv: per parameter point the varied keys, members, complete, then for each metric its
/// count, mean and 95% interval (mean -+ t s / sqrt(n)) over the complete members' seeds.
std::string summary_csv(const SweepPlan& plan, const std::vector<MemberRecord>& records);

}  // namespace shoal::sim
