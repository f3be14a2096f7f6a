#pragma once
// The control substeps of a fleet on the CPU kernels (ch. 5): what Backend::advance runs, once,
// for the CPU backend (the whole fleet) and for each MPI domain (its owned agents, the flags
// reduced over the ranks through sim::FleetParts), and the predator's substeps, which the GPU
// backend runs on its host copy of the predator too.
#include "kernels/control.hpp"
#include "scene/scene.hpp"
#include "sim/fleet_parts.hpp"
#include "sim/fleet_state.hpp"

namespace shoal::sim {

/// Builds the control kernel's parameters from a scene (gains, law, limits, h).
kernels::ControlParams control_params(const SceneParams& p);

/// One control substep of h seconds of the predator (4.34): backstepping with the evasion gains,
/// plant and reference on their arcs (no-op when inactive).
void predator_substep(PredatorState& q, const kernels::ControlParams& control, double h);

/// The predator's substeps of a call of k fleet substeps of h = control.h whose first flagged
/// substep is `flagged` (-1: none): as many as the fleet ran, the flagged one included, so a
/// flagged step stops the predator where it stops the fleet.
void predator_substeps(PredatorState& q, const kernels::ControlParams& control, int k, int flagged);

/// The substeps of one scene's fleet (Backend::advance's contract: never past the end of the
/// navigation step, any split of a step into calls gives the same bits).
class FleetSubsteps {
 public:
  explicit FleetSubsteps(const SceneParams& p);
  /// The control kernel's parameters (h included).
  const kernels::ControlParams& control() const { return control_; }
  /// k substeps of every agent of s and of s.predator; `first` when they open the navigation
  /// step (the unit headings are resynced from the angles then). Backstepping on the zero-order
  /// hold runs the fused trig-free kernel, each agent its k substeps in registers (an agent that
  /// raises a flag stops there, the others go on); otherwise the controller, the plant and the
  /// reference run substep by substep and every agent stops after the first substep in which any
  /// raised a flag. Returns that substep, or -1; over every part of the fleet when `parts` is
  /// given (collective then: every part calls advance with the same k and first).
  int advance(FleetState& s, int k, bool first, FleetParts* parts = nullptr) const;

 private:
  kernels::ControlParams control_;
  Integrator integrator_;
  bool fused_;  // backstepping on the zero-order hold: the fused trig-free substep kernel
};

}  // namespace shoal::sim
