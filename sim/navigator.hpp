#pragma once
// The navigation step of the fleet (thesis ch. 4): neighbours, sensing and ATC diffusion, the
// fish-prey velocity, evasion decisions, the new references, and the predator's reference.
#include <cstdint>
#include <span>

#include "sim/column.hpp"
#include "sim/fleet_state.hpp"
#include "sim/scene.hpp"

namespace shoal::sim {

/// Owns the scratch of the navigation kernels and runs them in the fixed order of a step.
class Navigator {
 public:
  /// Sizes the scratch for n agents.
  Navigator(const SceneParams& p, std::size_t n);
  /// Navigation step `step`: updates estimates, modes, fish-prey velocities and references in s.
  void navigate(FleetState& s, std::int64_t step, std::int64_t& captures);
  /// Neighbour lists of the last step: n_max entries per agent, -1 = none.
  std::span<const std::int32_t> neighbors() const { return neighbors_; }

 private:
  const SceneParams& p_;
  Column<std::int32_t> neighbors_;
};

}  // namespace shoal::sim
