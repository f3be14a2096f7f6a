#include "sim/cpu_backend.hpp"

#include "sim/navigator.hpp"

namespace shoal::sim {

CpuBackend::CpuBackend(const SceneParams& p, FleetState initial) : p_(p), state_(std::move(initial)), substeps_(p) {
  if (p.navigation.enabled) navigator_ = std::make_unique<Navigator>(p, state_.n);
}

CpuBackend::~CpuBackend() = default;

std::int64_t CpuBackend::navigate(std::int64_t step) {
  std::int64_t captures = 0;
  navigator_->navigate(state_, step, captures);
  return captures;
}

int CpuBackend::advance(int k, bool first) {
  if (navigator_ && k > 0) navigator_->positions_moved();
  return substeps_.advance(state_, k, first);
}

std::optional<FlaggedAgent> CpuBackend::first_flag() {
  // The lowest agent id, so the report does not depend on the thread count.
  return first_flagged_agent(state_.flags);
}

std::optional<NonFinite> CpuBackend::first_non_finite() { return find_non_finite(state_); }

NeighborLists CpuBackend::neighbors() {
  if (!navigator_) return {};
  return {navigator_->neighbors(), navigator_->counts()};
}

StepMetrics CpuBackend::metrics(std::int64_t step, double t, std::int64_t captures) {
  MetricsInput in{.p = p_, .s = state_, .neighbors = {}, .grid = {}, .step = step, .t = t, .captures = captures};
  if (navigator_) {
    in.neighbors = navigator_->neighbors();
    // Built in the navigator's scratch on the current positions; the next step reuses it.
    in.grid = navigator_->current_grid(state_);
  }
  return cpu_metrics(in);
}

void CpuBackend::restore(const FleetState& state, std::span<const std::int32_t> neighbor_ids,
                         std::span<const std::uint8_t> neighbor_counts) {
  state_ = state;
  if (navigator_) navigator_->restore(neighbor_ids, neighbor_counts);
}

std::size_t CpuBackend::bytes() const { return state_.bytes() + (navigator_ ? navigator_->bytes() : 0); }

}  // namespace shoal::sim
