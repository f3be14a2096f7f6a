#include "sim/row_snapshot.hpp"

#include <algorithm>

namespace shoal::sim {

std::array<std::span<const double>, RowSnapshot::kColumns> row_columns(const FleetState& s, bool estimates) {
  std::array<std::span<const double>, RowSnapshot::kColumns> c{};
  std::size_t k = 0;
  for (const AgentColumn& a : kAgentColumns) {
    if (a.source != RowSource::kState) continue;
    if (estimates || !a.estimate) c[k] = s.*a.state;
    ++k;
  }
  return c;
}

std::shared_future<void> ready_now() {
  std::promise<void> p;
  p.set_value();
  return p.get_future().share();
}

const RowSnapshot& HostRows::take(const FleetState& s, std::int64_t step, double t, RowNeeds needs) {
  snap_.col = {};
  snap_.mode = {};
  snap_.n = needs.agents ? s.n : 0;
  if (needs.agents) {
    const auto from = row_columns(s, needs.estimates);
    for (std::size_t c = 0; c < RowSnapshot::kColumns; ++c) {
      cols_[c].assign(from[c].begin(), from[c].end());
      snap_.col[c] = cols_[c];
    }
    mode_.assign(s.mode.begin(), s.mode.end());
    snap_.mode = mode_;
  }
  snap_.step = step;
  snap_.t = t;
  snap_.predator = s.predator;
  if (!snap_.ready.valid()) snap_.ready = ready_now();
  return snap_;
}

}  // namespace shoal::sim
