#pragma once
// The CPU backend: the state in CPU memory, the OpenMP/SIMD kernels of kernels/ in the fixed
// order of a step (docs/architecture.md).
#include <memory>

#include "sim/backend.hpp"
#include "sim/substeps.hpp"

namespace shoal::sim {

class Navigator;  // the fleet's navigation step (ch. 4), sim/navigator.hpp

/// Today's kernels on the CPU cores.
class CpuBackend final : public Backend {
 public:
  /// Takes the scene's initial state; the scene must outlive the backend.
  CpuBackend(const SceneParams& p, FleetState initial);
  ~CpuBackend() override;

  std::string_view name() const override { return "cpu"; }
  std::int64_t navigate(std::int64_t step) override;
  int advance(int k, bool first) override;
  std::optional<FlaggedAgent> first_flag() override;
  std::optional<NonFinite> first_non_finite() override;
  const FleetState& state() override { return state_; }
  NeighborLists neighbors() override;
  StepMetrics metrics(std::int64_t step, double t, std::int64_t captures) override;
  void restore(const FleetState& state, std::span<const std::int32_t> neighbor_ids,
               std::span<const std::uint8_t> neighbor_counts) override;
  std::size_t bytes() const override;

 private:
  const SceneParams& p_;
  FleetState state_;
  FleetSubsteps substeps_;
  std::unique_ptr<Navigator> navigator_;
};

}  // namespace shoal::sim
