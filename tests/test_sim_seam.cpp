// The backend seam and the step clock: however the run loop splits the substeps of a step to
// serve its events (rows, frames, samples, checkpoints), the state ends bitwise where a run with
// no events ends, on any thread count; and the clock lists exactly the events it promises.
#include <gtest/gtest.h>
#include <omp.h>

#include <set>
#include <vector>

#include "io/checkpoint.hpp"
#include "sim/backend.hpp"
#include "sim/simulation.hpp"
#include "sim/state_hash.hpp"
#include "sim/step_clock.hpp"
#include "support.hpp"

using namespace shoal;

namespace {

// Awkward cadences: 33 substeps a step, rows every 7 substeps, frames every 11 (3 a step),
// checkpoints every 5 steps.
const std::vector<std::string> kAwkward = {"scene.substeps=33", "output.every=7", "video.frames_per_step=3",
                                           "scene.duration=9"};

// Drives a simulation by the clock as the run loop does, restoring from a checkpoint at every
// checkpoint event into a fresh simulation (the way `shoal resume` continues).
std::uint64_t run_by_clock(const sim::Scene& scene, std::int64_t* events_served) {
  const sim::StepClock clock =
      sim::StepClock::of(scene, {.rows = true, .frames = true, .samples = true, .checkpoint_every = 5});
  auto s = std::make_unique<sim::Simulation>(scene);
  while (s->substep_index() < clock.total) {
    const std::int64_t next = clock.next(s->substep_index());
    s->advance(next - s->substep_index());
    const std::uint32_t due = clock.due(next);
    EXPECT_NE(due, 0u) << "the clock stopped at substep " << next << " with nothing due";
    ++*events_served;
    if (due & sim::kEventCheckpoint) {
      const sim::Checkpoint c = sim::parse_checkpoint(sim::checkpoint_bytes(
                                                          *s,
                                                          [] {
                                                            sim::RunTotals t;
                                                            t.run_id = std::string(32, '0');
                                                            return t;
                                                          }(),
                                                          ""),
                                                      "ck.bin");
      auto resumed = std::make_unique<sim::Simulation>(c.scene("ck.bin"));
      sim::restore_simulation(*resumed, c, "ck.bin");
      s = std::move(resumed);
    }
  }
  return sim::state_hash(s->state());
}

}  // namespace

TEST(Seam, EventsAtAwkwardCadencesKeepTheBits) {
  for (const char* name : {"thesis/predator_q1_49.toml", "thesis/single_q2.toml", "thesis/two_uav.toml"}) {
    const sim::Scene scene = test::repo_scene(name, kAwkward);
    omp_set_num_threads(1);
    sim::Simulation plain(scene);
    for (std::int64_t i = 0; i < scene.steps(); ++i) plain.step();
    for (int threads : {1, 2, 7}) {
      omp_set_num_threads(threads);
      std::int64_t served = 0;
      EXPECT_EQ(run_by_clock(scene, &served), sim::state_hash(plain.state())) << name << ", " << threads << " threads";
      EXPECT_GT(served, 3 * scene.steps()) << "events must split the steps";
    }
  }
}

TEST(Seam, ClockListsEveryEventOnce) {
  const sim::Scene scene = test::repo_scene(
      "thesis/single_q1.toml", {"scene.substeps=33", "output.every=7", "video.frames_per_step=3", "scene.duration=45"});
  const sim::StepClock c =
      sim::StepClock::of(scene, {.rows = true, .frames = true, .samples = true, .checkpoint_every = 5});
  ASSERT_EQ(c.substeps, 33);
  ASSERT_EQ(c.steps, 150);
  EXPECT_EQ(c.total, 150 * 33);
  EXPECT_EQ(c.frame_every, 11);
  EXPECT_EQ(c.sample_times, (std::vector<double>{10.0, 20.0, 40.0}));
  std::set<std::int64_t> visited;
  for (std::int64_t k = 0; k < c.total;) {
    const std::int64_t next = c.next(k);
    ASSERT_GT(next, k);
    ASSERT_LE(next, (k / 33 + 1) * 33) << "never past the end of the navigation step";
    // Nothing is due strictly between k and next.
    for (std::int64_t j = k + 1; j < next; ++j) ASSERT_EQ(c.due(j), 0u) << j;
    visited.insert(next);
    k = next;
  }
  std::int64_t rows = 0, frames = 0, checkpoints = 0, samples = 0, ends = 0;
  for (std::int64_t k : visited) {
    const std::uint32_t e = c.due(k);
    rows += (e & sim::kEventRow) != 0;
    frames += (e & sim::kEventFrame) != 0;
    checkpoints += (e & sim::kEventCheckpoint) != 0;
    samples += (e & sim::kEventSample) != 0;
    ends += (e & sim::kEventStepEnd) != 0;
  }
  EXPECT_EQ(rows, c.total / 7);
  EXPECT_EQ(frames, c.total / 11);
  EXPECT_EQ(ends, 150);
  EXPECT_EQ(checkpoints, 29);  // steps 5, 10, ..., 145: none at the last step
  EXPECT_EQ(samples, 3);
  // Without watchers only the step ends are events.
  const sim::StepClock bare = sim::StepClock::of(scene);
  EXPECT_EQ(bare.next(0), 33);
  EXPECT_EQ(bare.due(33), sim::kEventStepEnd | sim::kEventMetrics);
  // metrics.every = 10: t = 0, steps 10, 20, ..., and the last step (155 is not a multiple).
  const sim::StepClock thin =
      sim::StepClock::of(test::repo_scene("thesis/single_q1.toml", {"metrics.every=10", "scene.duration=46.5"}));
  ASSERT_EQ(thin.steps, 155);
  std::int64_t metric_rows = 0;
  for (std::int64_t k = 0; k <= thin.total; ++k) metric_rows += (thin.due(k) & sim::kEventMetrics) != 0;
  EXPECT_EQ(metric_rows, 1 + 15 + 1);
  EXPECT_EQ(thin.due(150 * 30) & sim::kEventMetrics, sim::kEventMetrics);
  EXPECT_EQ(thin.due(151 * 30) & sim::kEventMetrics, 0u);
  EXPECT_EQ(thin.due(155 * 30) & sim::kEventMetrics, sim::kEventMetrics);
}

// The flag scan every backend's first_flag runs: the lowest flagged index, in the first chunk, on
// a chunk's edges, in the last partial chunk, or none.
TEST(Seam, FirstFlaggedIsTheLowestSetIndex) {
  std::vector<std::uint8_t> flags(10000, 0);
  EXPECT_FALSE(sim::first_flagged(flags).has_value());
  EXPECT_FALSE(sim::first_flagged({}).has_value());
  for (const std::size_t at :
       {std::size_t{0}, std::size_t{1}, std::size_t{4095}, std::size_t{4096}, std::size_t{8191}, std::size_t{9999}}) {
    std::fill(flags.begin(), flags.end(), 0);
    flags[at] = 2;
    if (at + 3 < flags.size()) flags[at + 3] = 1;  // a later one is not the first
    flags.back() = flags.back() == 0 ? 4 : flags.back();
    const auto found = sim::first_flagged(flags);
    ASSERT_TRUE(found.has_value()) << at;
    EXPECT_EQ(*found, at);
  }
}
