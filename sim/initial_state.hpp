#pragma once
// The initial state of a scene (docs/model.md s8), the same for every backend.
#include "scene/scene.hpp"
#include "sim/fleet_state.hpp"

namespace shoal::sim {

/// Fills the initial state of a scene: [[agents]] or the jittered lattice, references, estimates.
void initialize_fleet(const SceneParams& p, FleetState& s);

}  // namespace shoal::sim
