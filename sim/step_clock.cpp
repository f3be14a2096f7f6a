#include "sim/step_clock.hpp"

#include <algorithm>
#include <cmath>

namespace shoal::sim {
namespace {

// Times of the single-agent error samples (s6.1 reports the errors at these instants).
constexpr double kSampleTimes[] = {10.0, 20.0, 40.0};

// The first multiple of `every` after k (every > 0).
std::int64_t next_multiple(std::int64_t k, std::int64_t every) { return (k / every + 1) * every; }

}  // namespace

StepClock StepClock::of(const Scene& scene, const ClockWatchers& w) {
  const SceneParams& p = scene.params;
  StepClock c;
  c.dt = p.scene.dt;
  c.substeps = p.scene.substeps;
  c.h = scene.h();
  c.steps = scene.steps();
  c.total = c.steps * c.substeps;
  c.row_every = w.rows ? p.output.every : 0;
  c.frame_every = w.frames ? c.substeps / p.video.frames_per_step : 0;
  c.checkpoint_every = w.checkpoint_every;
  if (w.samples) {
    for (const double t : kSampleTimes) {
      // The substep whose time is within half a substep of t (none when t is past the end).
      const auto k = static_cast<std::int64_t>(std::llround(t / c.h));
      if (k <= c.total && std::fabs(c.time(k) - t) < 0.5 * c.h) {
        c.sample_at.push_back(k);
        c.sample_times.push_back(t);
      }
    }
  }
  return c;
}

std::uint32_t StepClock::due(std::int64_t k) const {
  std::uint32_t e = 0;
  if (row_every > 0 && k % row_every == 0) e |= kEventRow;
  if (frame_every > 0 && k % frame_every == 0) e |= kEventFrame;
  if (std::binary_search(sample_at.begin(), sample_at.end(), k)) e |= kEventSample;
  if (k > 0 && at_step_start(k)) {
    e |= kEventStepEnd | kEventMetrics;
    const std::int64_t step = step_of(k);
    if (checkpoint_every > 0 && step % checkpoint_every == 0 && step < steps) e |= kEventCheckpoint;
  }
  return e;
}

std::int64_t StepClock::next(std::int64_t k) const {
  std::int64_t n = next_multiple(k, substeps);  // the step end is always an event
  if (row_every > 0) n = std::min(n, next_multiple(k, row_every));
  if (frame_every > 0) n = std::min(n, next_multiple(k, frame_every));
  const auto s = std::upper_bound(sample_at.begin(), sample_at.end(), k);
  if (s != sample_at.end()) n = std::min(n, *s);
  return n;
}

}  // namespace shoal::sim
