#pragma once
// The step clock: every count and cadence of a run, resolved once when the run starts. Time is
// counted in control substeps; a navigation step is `substeps` of them. The run loop asks the
// clock for the next substep at which something is due and what is due there, advances the
// backend to it and serves it (docs/architecture.md). The counts themselves have one definition
// each, beside the parameters (navigation_steps, control_substep: scene/scene.hpp); the cadences
// are resolved here, and nothing else derives either.
#include <cstdint>
#include <vector>

#include "scene/scene.hpp"

namespace shoal::sim {

/// What can be due at one substep (bit flags).
enum Event : std::uint32_t {
  kEventRow = 1u << 0,         ///< an agents.csv / predator.csv row (output.every substeps)
  kEventFrame = 1u << 1,       ///< a video frame (video.frames_per_step per navigation step)
  kEventSample = 1u << 2,      ///< a single-agent tracking-error sample (t = 10, 20, 40 s)
  kEventStepEnd = 1u << 3,     ///< a navigation step ends: numerical guard, progress, stop requests
  kEventMetrics = 1u << 4,     ///< a metrics.csv row: at t = 0, every metrics.every steps, the last step
  kEventCheckpoint = 1u << 5,  ///< a checkpoint (every K steps, not at the last one)
};

/// Who watches the run: each part asks for its events only when it exists.
struct ClockWatchers {
  bool rows = false;                  ///< an agents or predator writer is open
  bool frames = false;                ///< a video or frame observer is attached
  bool samples = false;               ///< single-agent error samples are taken
  std::int64_t checkpoint_every = 0;  ///< navigation steps between checkpoints (0: none)
};

/// The clock of one run.
struct StepClock {
  double dt = 0;                        ///< navigation step, s
  double h = 0;                         ///< control substep dt / substeps, s
  std::int64_t substeps = 1;            ///< control substeps per navigation step
  std::int64_t steps = 0;               ///< navigation steps in the run
  std::int64_t total = 0;               ///< control substeps in the run: steps * substeps
  std::int64_t row_every = 0;           ///< substeps between rows (0: no rows)
  std::int64_t frame_every = 0;         ///< substeps between frames (0: no frames)
  std::int64_t checkpoint_every = 0;    ///< steps between checkpoints (0: none)
  std::int64_t metrics_every = 1;       ///< steps between metrics rows (and always the last step)
  std::vector<std::int64_t> sample_at;  ///< substeps of the error samples, ascending
  std::vector<double> sample_times;     ///< their times, s (same order)

  /// Resolves the clock of a scene for these watchers (steps and h as Scene defines them).
  static StepClock of(const Scene& scene, const ClockWatchers& w = {});

  /// Time at substep k, s: k * h (never accumulated, so it never drifts).
  double time(std::int64_t k) const { return static_cast<double>(k) * h; }
  /// Navigation steps completed at substep k.
  std::int64_t step_of(std::int64_t k) const { return k / substeps; }
  /// True at a navigation-step boundary.
  bool at_step_start(std::int64_t k) const { return k % substeps == 0; }

  /// The events due at substep k (at k = 0: rows, frames, samples and metrics; no step end).
  std::uint32_t due(std::int64_t k) const;
  /// The first substep after k at which an event is due (at most the end of k's navigation step).
  std::int64_t next(std::int64_t k) const;
};

}  // namespace shoal::sim
