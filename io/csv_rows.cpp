#include "io/csv_rows.hpp"

#include <array>
#include <limits>
#include <optional>
#include <utility>

#include "sim/output_schema.hpp"
#include "sim/row_snapshot.hpp"

namespace shoal::sim {

namespace fs = std::filesystem;

namespace {

// One field of agents.csv's row: column K of kAgentColumns, chosen at compile time (the rows are
// the writer's hot loop: no dispatch per field).
template <std::size_t K>
void field(CsvWriter& w, const RowSnapshot& r, std::size_t i, const std::array<double, kDerivedColumns>& derived,
           const std::array<const double*, RowSnapshot::kColumns>& state) {
  constexpr AgentColumn c = kAgentColumns[K];
  if constexpr (c.source == RowSource::kStep) {
    w << r.step;
  } else if constexpr (c.source == RowSource::kTime) {
    w << r.t;
  } else if constexpr (c.source == RowSource::kId) {
    w << static_cast<std::int64_t>(i);
  } else if constexpr (c.source == RowSource::kState) {
    constexpr std::size_t from = agent_column_of(RowSource::kState, c.name);
    if constexpr (c.estimate)  // NaN (an empty field) when navigation is off and it is not sized
      w << (state[from] ? state[from][i] : std::numeric_limits<double>::quiet_NaN());
    else
      w << state[from][i];
  } else if constexpr (c.source == RowSource::kDerived) {
    w << derived[agent_column_of(RowSource::kDerived, c.name)];
  } else if constexpr (c.source == RowSource::kMode) {
    w << static_cast<std::int64_t>(r.mode[i]);
  }
}

// The rows of one instant with the first N columns.
template <std::size_t N>
void rows(CsvWriter& w, const RowSnapshot& r) {
  std::array<const double*, RowSnapshot::kColumns> state{};  // null: an estimate not sized
  for (std::size_t c = 0; c < RowSnapshot::kColumns; ++c) state[c] = r.col[c].size() >= r.n ? r.col[c].data() : nullptr;
  for (std::size_t i = 0; i < r.n; ++i) {
    const auto derived = derive_agent_values(r, i);
    [&]<std::size_t... K>(std::index_sequence<K...>) { (field<K>(w, r, i, derived, state), ...); }
    (std::make_index_sequence<N>{});
    w.end_row();
  }
}

// agents.csv: one row per agent per frame, the columns of kAgentColumns.
class CsvTrajectory final : public TrajectoryWriter {
 public:
  CsvTrajectory(const fs::path& dir, bool estimates, const TrajectoryResume* resume) : estimates_(estimates) {
    if (resume)
      w_.emplace(dir / "agents.csv", resume->position, resume->prefix ? &*resume->prefix : nullptr);
    else
      w_.emplace(dir / "agents.csv", agents_csv_header(estimates));
  }
  void write(const RowSnapshot& r) override {
    if (estimates_)
      rows<agent_columns(true)>(*w_, r);
    else
      rows<agent_columns(false)>(*w_, r);
  }
  std::uint64_t position() const override { return w_->size(); }
  void truncate(std::uint64_t p) override { w_->truncate(p); }
  void sync() override { w_->sync(); }
  void commit() override { w_->commit(); }
  void keep_partial_on_discard() override { w_->keep_partial_on_discard(); }
  std::string name() const override { return "agents.csv"; }
  std::string digest() override { return w_->sha256(); }

 private:
  std::optional<CsvWriter> w_;
  bool estimates_ = false;
};

}  // namespace

std::unique_ptr<TrajectoryWriter> make_csv_trajectory(const fs::path& dir, bool estimates,
                                                      const TrajectoryResume* resume) {
  return std::make_unique<CsvTrajectory>(dir, estimates, resume);
}

void write_predator_row(CsvWriter& w, std::int64_t step, double t, const PredatorState& q) {
  for (const PredatorColumn& c : kPredatorColumns) {
    if (c.source == RowSource::kStep)
      w << step;
    else if (c.source == RowSource::kTime)
      w << t;
    else
      w << q.*c.field;
  }
  w.end_row();
}

void write_metrics_row(CsvWriter& w, const StepMetrics& m) {
  for (const auto& c : kMetricsColumns) {
    if (c.real)
      w << m.*c.real;
    else
      w << m.*c.count;
  }
  w.end_row();
}

}  // namespace shoal::sim
