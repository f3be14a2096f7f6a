#pragma once
// The output schema: the one list of the columns of each output file (name, type, unit,
// description) — agents.csv / agents.h5, predator.csv, metrics.csv — and of the fields of the
// metrics' block partials. Everything else is derived from these lists: the CSV headers and rows,
// agents.h5's datasets with their units and description attributes, the readers and the resume
// verifier, run.json's "schema" block (which the Python reader follows) and the offsets at which
// the GPU's metrics shader packs the partials. Adding a column is one entry here plus the code
// that computes its value (docs/robustness.md describes the files).
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "sim/fleet_state.hpp"
#include "sim/metrics.hpp"
#include "sim/trajectory_frame.hpp"

namespace shoal::sim {

/// How a column's values are stored: agents.h5's dataset type, run.json's "type" (numpy's names).
enum class ValueType : std::uint8_t { kFloat64, kInt64, kUint8 };

/// "float64", "int64" or "uint8".
constexpr std::string_view value_type_name(ValueType t) {
  return t == ValueType::kFloat64 ? "float64" : t == ValueType::kInt64 ? "int64" : "uint8";
}
/// Bytes of one value.
constexpr std::size_t value_size(ValueType t) { return t == ValueType::kUint8 ? 1 : 8; }

/// What every schema entry says of its column.
struct OutputColumn {
  std::string_view name;  ///< the CSV header field, agents.h5's dataset, run.json's name
  ValueType type;
  std::string_view unit;         ///< SI, angles in rad; "1" for counts, ids and fractions
  std::string_view description;  ///< agents.h5's "description" attribute, run.json's
};

/// Where a row column's values come from.
enum class RowSource : std::uint8_t {
  kStep,      ///< the instant's navigation step (one value a frame)
  kTime,      ///< the instant's time (one value a frame)
  kId,        ///< the agent's index (agents.csv's id; agents.h5's /id)
  kState,     ///< a double column of the state, copied into RowSnapshot (`state`)
  kDerived,   ///< computed from the snapshot's columns by derive_agent_values (sim/row_snapshot.hpp)
  kMode,      ///< the agent's mode byte
  kPredator,  ///< a field of the predator (`predator`)
};

/// One column of agents.csv (in its order) and dataset of agents.h5.
struct AgentColumn : OutputColumn {
  RowSource source;
  bool estimate = false;                                  ///< written only with output.estimates
  Column<double> FleetState::*state = nullptr;            ///< kState: the column copied
  std::vector<double> TrajectoryFrame::*frame = nullptr;  ///< where a reader puts a per-agent double
  std::string_view legend = {};                           ///< agents.h5's "legend" attribute
};

/// One column of predator.csv.
struct PredatorColumn : OutputColumn {
  RowSource source;                        ///< kStep, kTime or kPredator
  double PredatorState::*field = nullptr;  ///< kPredator
};

/// One field of a record written or packed as numbers (a metrics.csv row, a metrics partial).
template <class Record>
struct RecordField : OutputColumn {
  double Record::*real = nullptr;         ///< kFloat64
  std::int64_t Record::*count = nullptr;  ///< kInt64
};

// clang-format off
/// agents.csv's columns in order; agents.h5 holds /t, /step (frames), then one (frames, agents)
/// dataset per per-agent column in this order, and /id (agents). The estimates come last.
inline constexpr auto kAgentColumns = [] {
  using enum ValueType;
  using enum RowSource;
  using C = AgentColumn;
  using S = FleetState;
  using F = TrajectoryFrame;
  return std::to_array<C>({
      {{"step", kInt64, "1", "navigation steps completed at t"}, kStep},
      {{"t", kFloat64, "s", "simulated time of the frame"}, kTime},
      {{"id", kInt64, "1", "agent id (the id column of agents.csv)"}, kId},
      {{"x", kFloat64, "m", "position x"}, kState, false, &S::x, &F::x},
      {{"y", kFloat64, "m", "position y"}, kState, false, &S::y, &F::y},
      {{"theta", kFloat64, "rad", "heading"}, kState, false, &S::theta, &F::theta},
      {{"u1", kFloat64, "m/s", "control input: forward speed"}, kState, false, &S::u1, &F::u1},
      {{"u2", kFloat64, "rad/s", "control input: turn rate"}, kState, false, &S::u2, &F::u2},
      {{"xd", kFloat64, "m", "reference position x_d"}, kState, false, &S::xd, &F::xd},
      {{"yd", kFloat64, "m", "reference position y_d"}, kState, false, &S::yd, &F::yd},
      {{"thetad", kFloat64, "rad", "reference heading theta_d"}, kState, false, &S::thetad, &F::thetad},
      {{"vd", kFloat64, "m/s", "reference speed v_d"}, kState, false, &S::vd, &F::vd},
      {{"wd", kFloat64, "rad/s", "reference turn rate w_d"}, kState, false, &S::wd, &F::wd},
      {{"zx", kFloat64, "m", "tracking error along the heading (5.15)"}, kDerived, false, nullptr, &F::zx},
      {{"zy", kFloat64, "m", "tracking error across the heading (5.15)"}, kDerived, false, nullptr, &F::zy},
      {{"ztheta", kFloat64, "rad", "heading error theta_d - theta, wrapped (5.15)"}, kDerived, false, nullptr, &F::ztheta},
      {{"mode", kUint8, "1", "agent mode (see the legend attribute)"}, kMode, false, nullptr, nullptr,
       "0 forage, 1 evade, 2 captured"},
      {{"wf_x", kFloat64, "m", "food estimate w^f x (4.4)"}, kState, true, &S::wf_x, &F::wf_x},
      {{"wf_y", kFloat64, "m", "food estimate w^f y (4.4)"}, kState, true, &S::wf_y, &F::wf_y},
      {{"wp_x", kFloat64, "m", "predator estimate w^p x (4.4); meaningful while the predator is active"}, kState, true,
       &S::wp_x, &F::wp_x},
      {{"wp_y", kFloat64, "m", "predator estimate w^p y (4.4); meaningful while the predator is active"}, kState, true,
       &S::wp_y, &F::wp_y},
  });
}();

/// predator.csv's columns in order.
inline constexpr auto kPredatorColumns = [] {
  using enum ValueType;
  using enum RowSource;
  using Q = PredatorState;
  return std::to_array<PredatorColumn>({
      {{"step", kInt64, "1", "navigation steps completed at t"}, kStep},
      {{"t", kFloat64, "s", "simulated time of the row"}, kTime},
      {{"x", kFloat64, "m", "predator position x"}, kPredator, &Q::x},
      {{"y", kFloat64, "m", "predator position y"}, kPredator, &Q::y},
      {{"theta", kFloat64, "rad", "predator heading"}, kPredator, &Q::theta},
      {{"xd", kFloat64, "m", "predator reference position x_d (4.34)"}, kPredator, &Q::xd},
      {{"yd", kFloat64, "m", "predator reference position y_d (4.34)"}, kPredator, &Q::yd},
  });
}();

/// metrics.csv's columns in order: every field of StepMetrics (docs/model.md s9).
inline constexpr auto kMetricsColumns = [] {
  using enum ValueType;
  using M = StepMetrics;
  using R = RecordField<M>;
  return std::to_array<R>({
      {{"step", kInt64, "1", "navigation steps completed"}, nullptr, &M::step},
      {{"t", kFloat64, "s", "simulated time"}, &M::t},
      {{"centroid_food_dist", kFloat64, "m", "distance of the active agents' centroid to the food"}, &M::centroid_food_dist},
      {{"reach_fraction", kFloat64, "1", "fraction of the agents within food.reach_radius of the food"}, &M::reach_fraction},
      {{"min_pair_dist", kFloat64, "m", "minimum pairwise distance (NaN: no pair within R)"}, &M::min_pair_dist},
      {{"close_pairs", kInt64, "1", "pairs closer than metrics.safety_distance"}, nullptr, &M::close_pairs},
      {{"spacing_error", kFloat64, "m", "mean | |x_l - x_k| - r | over neighbour pairs"}, &M::spacing_error},
      {{"spacing_in_band", kFloat64, "1", "fraction of neighbour pairs with r - eps <= |x_l - x_k| <= r + eps (4.16)"},
       &M::spacing_in_band},
      {{"components", kInt64, "1", "connected components of the range-R graph"}, nullptr, &M::components},
      {{"polarization", kFloat64, "1", "|sum v_k| / sum |v_k|, v_k = u1 (cos theta, sin theta)"}, &M::polarization},
      {{"forage", kInt64, "1", "agents foraging"}, nullptr, &M::forage},
      {{"evade", kInt64, "1", "agents evading"}, nullptr, &M::evade},
      {{"captured", kInt64, "1", "agents captured"}, nullptr, &M::captured},
      {{"min_predator_dist", kFloat64, "m", "minimum agent-predator distance"}, &M::min_predator_dist},
      {{"captures", kInt64, "1", "captures so far"}, nullptr, &M::captures},
      {{"rms_zx", kFloat64, "m", "RMS tracking error along the heading (5.15)"}, &M::rms_zx},
      {{"rms_zy", kFloat64, "m", "RMS tracking error across the heading (5.15)"}, &M::rms_zy},
      {{"rms_ztheta", kFloat64, "rad", "RMS heading error (5.15)"}, &M::rms_ztheta},
  });
}();

/// The fields of a metrics block partial (MetricsPartial) in the order the GPU packs them: its
/// metrics shader gets one #define PART_<NAME> offset each (metrics_partial_defines).
inline constexpr auto kMetricsPartialFields = [] {
  using enum ValueType;
  using P = MetricsPartial;
  using R = RecordField<P>;
  return std::to_array<R>({
      {{"cx", kFloat64, "m", "sum of the active agents' x"}, &P::cx},
      {{"cy", kFloat64, "m", "sum of the active agents' y"}, &P::cy},
      {{"vx", kFloat64, "m/s", "sum of u1 cos theta"}, &P::vx},
      {{"vy", kFloat64, "m/s", "sum of u1 sin theta"}, &P::vy},
      {{"vsum", kFloat64, "m/s", "sum of |u1|"}, &P::vsum},
      {{"zx2", kFloat64, "m^2", "sum of zx^2 (5.15)"}, &P::zx2},
      {{"zy2", kFloat64, "m^2", "sum of zy^2 (5.15)"}, &P::zy2},
      {{"zt2", kFloat64, "rad^2", "sum of ztheta^2 (5.15)"}, &P::zt2},
      {{"min_pred2", kFloat64, "m^2", "minimum squared agent-predator distance"}, &P::min_pred2},
      {{"min_pair2", kFloat64, "m^2", "minimum squared distance of a pair within R"}, &P::min_pair2},
      {{"spacing_sum", kFloat64, "m", "sum of the neighbour pairs' spacing errors"}, &P::spacing_sum},
      {{"reached", kInt64, "1", "agents within the food's reach radius"}, nullptr, &P::reached},
      {{"active", kInt64, "1", "agents not captured"}, nullptr, &P::active},
      {{"forage", kInt64, "1", "agents foraging"}, nullptr, &P::forage},
      {{"evade", kInt64, "1", "agents evading"}, nullptr, &P::evade},
      {{"captured", kInt64, "1", "agents captured"}, nullptr, &P::captured},
      {{"close", kInt64, "1", "pairs closer than the safety distance"}, nullptr, &P::close},
      {{"spacing_pairs", kInt64, "1", "neighbour pairs"}, nullptr, &P::spacing_pairs},
      {{"roots", kInt64, "1", "roots of the union-find over the grid entries"}, nullptr, &P::roots},
      {{"in_band", kInt64, "1", "neighbour pairs within the spacing band (4.16)"}, nullptr, &P::in_band},
  });
}();
// clang-format on

/// Whether each field of `fields` names one member of the type it says.
template <class Record, std::size_t N>
constexpr bool record_fields_valid(const std::array<RecordField<Record>, N>& fields) {
  for (const auto& f : fields)
    if ((f.type == ValueType::kFloat64) != (f.real != nullptr) || (f.type == ValueType::kInt64) != (f.count != nullptr))
      return false;
  return true;
}
static_assert(record_fields_valid(kMetricsColumns) && record_fields_valid(kMetricsPartialFields));
// Every member listed: the records hold 8-byte fields only, one per entry.
static_assert(sizeof(StepMetrics) == 8 * kMetricsColumns.size(), "a StepMetrics field without a schema entry");
static_assert(sizeof(MetricsPartial) == 8 * kMetricsPartialFields.size(), "a MetricsPartial field without an entry");

/// Index of the agents.csv column `name`.
constexpr std::size_t agent_column(std::string_view name) {
  for (std::size_t k = 0; k < kAgentColumns.size(); ++k)
    if (kAgentColumns[k].name == name) return k;
  throw "no such agents.csv column";  // a compile-time error where it is evaluated as a constant
}

/// Agents.csv columns of source `s` (among the first `upto`), and the index of `name` among them.
constexpr std::size_t count_agent_columns(RowSource s, std::size_t upto = kAgentColumns.size()) {
  std::size_t n = 0;
  for (std::size_t k = 0; k < upto; ++k) n += kAgentColumns[k].source == s;
  return n;
}
constexpr std::size_t agent_column_of(RowSource s, std::string_view name) {
  return count_agent_columns(s, agent_column(name));
}

/// The estimates come last (a file without them is a prefix of the columns).
constexpr bool estimates_last() {
  bool seen = false;
  for (const AgentColumn& c : kAgentColumns) {
    if (seen && !c.estimate) return false;
    seen = seen || c.estimate;
  }
  return true;
}
static_assert(estimates_last());

/// Columns of agents.csv with or without output.estimates.
constexpr std::size_t agent_columns(bool estimates) {
  std::size_t n = 0;
  for (const AgentColumn& c : kAgentColumns) n += estimates || !c.estimate;
  return n;
}

/// agents.csv's header line (no newline).
std::string agents_csv_header(bool estimates);
/// predator.csv's header line.
std::string predator_csv_header();
/// metrics.csv's header line.
std::string metrics_csv_header();

/// The GLSL #defines by which gpu/shaders/metrics.comp packs a partial: "PART_<NAME> <k>u", the
/// offset of each field of kMetricsPartialFields (its name upper case), and "PART_FIELDS <n>u".
std::vector<std::string> metrics_partial_defines();

/// The metrics partial from the doubles the GPU packed (kMetricsPartialFields' order; counts are
/// exact in a double).
MetricsPartial metrics_partial_from(const double* fields);

}  // namespace shoal::sim
