#pragma once
// Simulation: a scene being simulated. It owns the scene, its step clock, the counters (substeps
// done, captures) and the backend that holds the state and runs the kernels; it is the only
// place that knows the order of a step: navigation when a navigation step opens, then control
// substeps (see docs/architecture.md).
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>

#include "scene/scene.hpp"
#include "sim/backend.hpp"
#include "sim/fleet_state.hpp"
#include "sim/frame.hpp"
#include "sim/metrics.hpp"
#include "sim/step_clock.hpp"

namespace shoal::sim {

/// A run that cannot go on (a kernel raised an error flag); the message is one line.
class SimulationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A scene being simulated.
class Simulation {
 public:
  /// Builds the initial state of the scene (docs/model.md s8) on the backend the scene asks for.
  explicit Simulation(Scene scene);
  ~Simulation();
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  /// Advances by k >= 1 control substeps, never past the end of the current navigation step; a
  /// navigation step opening here runs its navigation first. Throws SimulationError, leaving the
  /// state at the flagged substep, when a kernel flags a problem (FL singularity, non-finite value).
  void advance(std::int64_t k);
  /// Runs to the end of the current navigation step (one whole step from a step boundary).
  void step();

  /// The scene as loaded.
  const Scene& scene() const { return scene_; }
  /// Counts and time of this scene (no output cadences).
  const StepClock& clock() const { return clock_; }
  /// The backend (run.json records its name).
  Backend& backend() const { return *backend_; }
  /// The state, read-only (a readback for a backend whose state lives elsewhere).
  const FleetState& state() const { return backend_->state(); }
  /// Navigation steps completed at the current time (a row written after the last substep of
  /// step i already reads i + 1).
  std::int64_t step_index() const { return clock_.step_of(substep_); }
  /// Control substeps completed since the start.
  std::int64_t substep_index() const { return substep_; }
  /// Simulated time, s: substep_index * h (never accumulated, so never drifts).
  double time() const { return clock_.time(substep_); }
  /// Captures so far.
  std::int64_t captures() const { return captures_; }
  /// Neighbour lists of the last navigation step (stride n_max, -1 = none); empty without navigation.
  std::span<const std::int32_t> neighbors() const { return backend_->neighbors().ids; }
  /// Metrics of the current state.
  StepMetrics metrics() { return backend_->metrics(step_index(), time(), captures_); }
  /// The current instant for a renderer.
  FrameView frame() const;
  /// The frame with the poses on the device where the backend keeps them there
  /// (FrameView::device; no readback), else frame().
  FrameView device_frame() const;
  /// Bytes held by the backend for the fleet.
  std::size_t bytes() const { return backend_->bytes(); }

  /// Continues from a checkpoint: the state, neighbour lists and counters (sizes already checked).
  void restore(const FleetState& state, std::span<const std::int32_t> neighbor_ids,
               std::span<const std::uint8_t> neighbor_counts, std::int64_t substep, std::int64_t captures);

 private:
  FrameView frame_of(const FleetState& s, const DeviceAgents* device, bool with_neighbors) const;
  void check_flags(const char* phase);

  Scene scene_;
  StepClock clock_;
  std::unique_ptr<Backend> backend_;
  std::int64_t substep_ = 0;
  std::int64_t captures_ = 0;
};

}  // namespace shoal::sim
