#include "io/csv_rows.hpp"

#include <array>
#include <limits>
#include <optional>
#include <span>

#include "sim/output_schema.hpp"
#include "sim/row_snapshot.hpp"

namespace shoal::sim {

namespace fs = std::filesystem;

namespace {

// agents.csv: one row per agent per frame, the columns of kAgentColumns.
class CsvTrajectory final : public TrajectoryWriter {
 public:
  CsvTrajectory(const fs::path& dir, bool estimates, const TrajectoryResume* resume)
      : columns_(agent_columns(estimates)) {
    if (resume)
      w_.emplace(dir / "agents.csv", resume->position, resume->prefix ? &*resume->prefix : nullptr);
    else
      w_.emplace(dir / "agents.csv", agents_csv_header(estimates));
    for (std::size_t k = 0; k < kAgentColumns.size(); ++k) {
      const RowSource s = kAgentColumns[k].source;
      if (s == RowSource::kState || s == RowSource::kDerived) from_[k] = agent_column_of(s, kAgentColumns[k].name);
    }
  }
  void write(const RowSnapshot& r) override {
    CsvWriter& w = *w_;
    for (std::size_t i = 0; i < r.n; ++i) {
      const auto derived = derive_agent_values(r, i);
      for (std::size_t k = 0; k < columns_; ++k) {
        switch (kAgentColumns[k].source) {
          case RowSource::kStep:
            w << r.step;
            break;
          case RowSource::kTime:
            w << r.t;
            break;
          case RowSource::kId:
            w << static_cast<std::int64_t>(i);
            break;
          case RowSource::kState:
            w << value(r.col[from_[k]], i);
            break;
          case RowSource::kDerived:
            w << derived[from_[k]];
            break;
          case RowSource::kMode:
            w << static_cast<std::int64_t>(r.mode[i]);
            break;
          case RowSource::kPredator:
            break;
        }
      }
      w.end_row();
    }
  }
  std::uint64_t position() const override { return w_->size(); }
  void truncate(std::uint64_t p) override { w_->truncate(p); }
  void sync() override { w_->sync(); }
  void commit() override { w_->commit(); }
  void keep_partial_on_discard() override { w_->keep_partial_on_discard(); }
  std::string name() const override { return "agents.csv"; }
  std::string digest() override { return w_->sha256(); }

 private:
  // A state column's value; NaN (an empty field) for an estimate when navigation is off and it is
  // not sized.
  static double value(std::span<const double> c, std::size_t i) {
    return i < c.size() ? c[i] : std::numeric_limits<double>::quiet_NaN();
  }
  std::optional<CsvWriter> w_;
  std::size_t columns_;                                   // written: without the estimates, or all
  std::array<std::size_t, kAgentColumns.size()> from_{};  // kState: RowSnapshot column; kDerived: index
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
