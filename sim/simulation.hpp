#pragma once
// Simulation: owns the fleet state and the fixed order of a step. This is the only place that
// knows what a step is (see docs/architecture.md for the order, equation by equation).
#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <vector>

#include "kernels/grid.hpp"
#include "sim/fleet_state.hpp"
#include "sim/frame.hpp"
#include "sim/scene.hpp"

namespace shoal::sim {

/// A run that cannot go on (a kernel raised an error flag); the message is one line.
class SimulationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Navigator;  // the fleet's navigation step (ch. 4), sim/navigator.hpp

/// A scene being simulated.
class Simulation {
 public:
  /// Builds the initial state of the scene (MODEL.md s8); throws SceneError on an impossible one.
  explicit Simulation(Scene scene);
  ~Simulation();
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  /// Called after every control substep with the simulation in its new state.
  using SubstepHook = std::function<void(const Simulation&)>;

  /// Runs one navigation step: navigation (when enabled) then scene.substeps control substeps.
  /// Throws SimulationError, leaving the state of the last completed substep, when a kernel flags
  /// a problem (FL singularity, non-finite value).
  void step(const SubstepHook& on_substep = {});

  /// The scene as loaded.
  const Scene& scene() const { return scene_; }
  /// The state (read-only for callers).
  const FleetState& state() const { return state_; }
  /// Navigation steps completed at the current time: substep_index / substeps (so a row written
  /// after the last substep of step i already reads i + 1).
  std::int64_t step_index() const { return substep_ / scene_.params.scene.substeps; }
  /// Control substeps completed since the start.
  std::int64_t substep_index() const { return substep_; }
  /// Simulated time, s: substep_index * h (never accumulated, so never drifts).
  double time() const { return static_cast<double>(substep_) * h_; }
  /// Captures so far.
  std::int64_t captures() const { return captures_; }
  /// Neighbour lists of the last navigation step (stride n_max, -1 = none); empty without navigation.
  std::span<const std::int32_t> neighbors() const;
  /// The current instant for a renderer.
  FrameView frame() const;
  /// Cell list of the current positions (cells of side R, captured agents left out), built into
  /// the navigator's scratch for pair queries (metrics); ok == false without navigation.
  kernels::GridView current_grid();
  /// Bytes held by the state and the navigation scratch.
  std::size_t bytes() const;

 private:
  friend struct CheckpointAccess;  // sim/checkpoint.cpp saves and restores the counters and state
  void substep();
  void check_flags(const char* phase);

  Scene scene_;
  FleetState state_;
  kernels::ControlParams control_;
  double h_;
  std::int64_t substep_ = 0;
  std::int64_t captures_ = 0;
  std::unique_ptr<Navigator> navigator_;
};

/// Builds the control kernel's parameters from a scene (gains, law, limits, h).
kernels::ControlParams control_params(const SceneParams& p);

/// Fills the initial state of a scene: [[agents]] or the jittered lattice, references, estimates.
void initialize_fleet(const SceneParams& p, FleetState& s);

}  // namespace shoal::sim
