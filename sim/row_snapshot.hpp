#pragma once
// One instant's trajectory rows (agents.csv or agents.h5, and predator.csv), taken from the
// backend when they are due and held apart from the state, so that the output thread
// (io/output_worker.hpp) formats and writes them while the run steps on. A backend whose state
// lives in device memory fills one by an asynchronous copy: `ready` says when it has landed.
#include <array>
#include <cstddef>
#include <cstdint>
#include <future>
#include <span>
#include <vector>

#include "kernels/unicycle.hpp"
#include "sim/fleet_state.hpp"
#include "sim/output_schema.hpp"

namespace shoal::sim {

/// What a run's rows need of an instant: the agents' columns (agents.csv/agents.h5), with or
/// without the estimates; the predator is always there (predator.csv).
struct RowNeeds {
  bool agents = true;
  bool estimates = false;
};

/// What the row writers read of one instant: the state columns of agents.csv (RowSource::kState,
/// in its order) and the predator.
struct RowSnapshot {
  /// The snapshot's columns: agents.csv's kState columns; those without output.estimates first.
  static constexpr std::size_t kColumns = count_agent_columns(RowSource::kState);
  static constexpr std::size_t kPlainColumns = kColumns - [] {
    std::size_t n = 0;
    for (const AgentColumn& c : kAgentColumns) n += c.source == RowSource::kState && c.estimate;
    return n;
  }();
  /// The index of the column `name` (agents.csv's name) among them.
  static constexpr std::size_t column(std::string_view name) { return agent_column_of(RowSource::kState, name); }
  static constexpr std::size_t kX = agent_column_of(RowSource::kState, "x");

  std::int64_t step = 0;  ///< navigation steps completed at the instant
  double t = 0;           ///< simulated time, s
  std::size_t n = 0;      ///< agents (0 when RowNeeds::agents is false)
  /// n values each; the estimates (from kPlainColumns) are empty unless asked for and the scene navigates.
  std::array<std::span<const double>, kColumns> col;
  std::span<const std::uint8_t> mode;
  PredatorState predator;
  /// Ready once the columns hold the instant; the writer waits on it (a device's copy in flight).
  std::shared_future<void> ready;
};

/// Host memory for snapshots of a state in host memory (the CPU and MPI backends): the columns are
/// copied at once, so the snapshot is ready when taken. It is valid until the next take().
class HostRows {
 public:
  const RowSnapshot& take(const FleetState& s, std::int64_t step, double t, RowNeeds needs);

 private:
  std::array<std::vector<double>, RowSnapshot::kColumns> cols_;
  std::vector<std::uint8_t> mode_;
  RowSnapshot snap_;
};

/// The columns of `s` in RowSnapshot's order (estimates empty unless `estimates`).
std::array<std::span<const double>, RowSnapshot::kColumns> row_columns(const FleetState& s, bool estimates);

/// Agents.csv's derived columns (RowSource::kDerived, in its order) of agent i: the tracking
/// errors (5.15) of its pose against its reference.
inline constexpr std::size_t kDerivedColumns = count_agent_columns(RowSource::kDerived);
inline std::array<double, kDerivedColumns> derive_agent_values(const RowSnapshot& r, std::size_t i) {
  using R = RowSnapshot;
  static constexpr std::size_t x = R::column("x"), y = R::column("y"), theta = R::column("theta");
  static constexpr std::size_t xd = R::column("xd"), yd = R::column("yd"), thetad = R::column("thetad");
  static constexpr std::size_t zx = agent_column_of(RowSource::kDerived, "zx"),
                               zy = agent_column_of(RowSource::kDerived, "zy"),
                               ztheta = agent_column_of(RowSource::kDerived, "ztheta");
  const auto& c = r.col;
  const kernels::TrackingError e =
      kernels::tracking_error({c[x][i], c[y][i], c[theta][i]}, c[xd][i], c[yd][i], c[thetad][i]);
  std::array<double, kDerivedColumns> out{};
  out[zx] = e.zx;
  out[zy] = e.zy;
  out[ztheta] = e.ztheta;
  return out;
}

/// A future that is ready now.
std::shared_future<void> ready_now();

}  // namespace shoal::sim
