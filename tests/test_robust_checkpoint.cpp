// Checkpoints: every column is saved, a restored simulation continues bitwise, and a corrupt,
// truncated, foreign or mismatched checkpoint is refused with one clear line.
#include <gtest/gtest.h>
#include <omp.h>

#include <set>
#include <string>
#include <string_view>

#include "io/checkpoint.hpp"
#include "scene/scene_schema.hpp"
#include "sim/memory_estimate.hpp"
#include "sim/simulation.hpp"
#include "sim/state_hash.hpp"
#include "support.hpp"

using namespace shoal;

namespace {

std::string error_of(const std::string& bytes) {
  try {
    sim::parse_checkpoint(bytes, "ck.bin");
  } catch (const sim::CheckpointError& e) {
    return e.what();
  }
  return "";
}

sim::RunTotals some_progress() {
  sim::RunTotals p;
  p.min_pair_dist = 1.25;
  p.min_predator_dist = 3.5;
  p.max_components = 4;
  p.reach_time = 12.3;
  p.last.step = 7;
  p.last.rms_zx = 0.5;
  p.samples = {{{1, 2, 3}}, {}, {{4, 5, 6}, {7, 8, 9}}};
  p.outputs = {{"agents.csv", 1234, std::string(64, 'a')}, {"metrics.csv", 99, std::string(64, '0')}};
  p.run_id = "0123456789abcdef0123456789abcdef";
  p.wall_seconds = 2.5;
  return p;
}

// Totals with nothing but a run id (a checkpoint always has one).
sim::RunTotals with_run_id() {
  sim::RunTotals p;
  p.run_id = "00000000000000000000000000000001";
  return p;
}

}  // namespace

// Fails when a column is added to FleetState but not to its registry (for_each_column), which
// every consumer (resize, bytes, checkpoints, hash, guard) iterates: the registry must visit
// every Column member, each once, with a distinct name.
TEST(Checkpoint, RegistryListsEveryColumnOfFleetState) {
  sim::FleetState s;
  std::set<const void*> seen;
  std::set<std::string_view> names;
  sim::FleetState::for_each_column(s, [&](const sim::ColumnInfo& c, auto& col) {
    EXPECT_TRUE(seen.insert(&col).second) << c.name;
    EXPECT_TRUE(names.insert(c.name).second) << c.name;
  });
  static_assert(sizeof(sim::Column<double>) == sizeof(sim::Column<std::uint8_t>));
  const std::size_t members =
      (sizeof(sim::FleetState) - sizeof(s.n) - sizeof(s.predator)) / sizeof(sim::Column<double>);
  EXPECT_EQ(seen.size(), members);
  // Resize sizes what the registry lists: navigation columns only with navigation.
  for (bool nav : {false, true}) {
    s.resize(1000, nav);
    std::size_t bytes = 0;
    sim::FleetState::for_each_column(s, [&](const sim::ColumnInfo& c, const auto& col) {
      EXPECT_EQ(col.size(), c.tag == sim::ColumnTag::kNavigation && !nav ? 0u : 1000u) << c.name;
      bytes += col.size() * sizeof(col[0]);
    });
    EXPECT_LE(bytes, s.bytes());
  }
}

TEST(Checkpoint, RoundTripsEveryField) {
  sim::Simulation a(test::repo_scene("thesis/predator_q1_49.toml", {"scene.duration=30"}));
  for (int i = 0; i < 5; ++i) a.step();
  const sim::RunTotals p = some_progress();
  const std::string bytes = sim::checkpoint_bytes(a, p, "shoal run x");
  const sim::Checkpoint c = sim::parse_checkpoint(bytes, "ck.bin");
  EXPECT_EQ(c.substep, a.substep_index());
  EXPECT_EQ(c.captures, a.captures());
  EXPECT_EQ(c.command_line, "shoal run x");
  EXPECT_EQ(c.overrides, std::vector<std::string>{"scene.duration=30"});
  EXPECT_EQ(sim::state_hash(c.state), sim::state_hash(a.state()));
  EXPECT_EQ(c.neighbors.size(), a.neighbors().size());
  EXPECT_EQ(c.progress.max_components, 4);
  EXPECT_EQ(c.progress.reach_time, 12.3);
  EXPECT_EQ(c.progress.last.step, 7);
  EXPECT_EQ(c.progress.samples.size(), 3u);
  EXPECT_EQ(c.progress.samples[2][1].zy, 8.0);
  EXPECT_EQ(c.progress.outputs, p.outputs);
  EXPECT_EQ(c.progress.run_id, p.run_id);
  EXPECT_EQ(c.output("ck.bin", "metrics.csv"), 99u);
  EXPECT_THROW(c.output("ck.bin", "predator.csv"), sim::CheckpointError);
  const sim::Scene s = c.scene("ck.bin");
  EXPECT_EQ(s.sha256, a.scene().sha256);
  EXPECT_DOUBLE_EQ(s.params.scene.duration, 30.0);
}

// A run checkpointed midway and restored into a new simulation (with another thread count) ends
// in bitwise the same state as one that never stopped.
TEST(Checkpoint, RestoredSimulationContinuesBitwise) {
  for (const char* scene : {"thesis/predator_q3_49.toml", "thesis/single_q2.toml"}) {
    const sim::Scene sc = test::repo_scene(scene, {"scene.duration=15"});
    const std::int64_t steps = sc.steps(), cut = steps / 3;
    omp_set_num_threads(2);
    sim::Simulation whole(sc);
    for (std::int64_t i = 0; i < steps; ++i) whole.step();

    omp_set_num_threads(1);
    sim::Simulation first(sc);
    for (std::int64_t i = 0; i < cut; ++i) first.step();
    const sim::Checkpoint c = sim::parse_checkpoint(sim::checkpoint_bytes(first, with_run_id(), ""), "ck.bin");
    omp_set_num_threads(2);
    sim::Simulation second(c.scene("ck.bin"));
    sim::restore_simulation(second, c, "ck.bin");
    EXPECT_EQ(sim::state_hash(second.state()), sim::state_hash(first.state())) << scene;
    EXPECT_EQ(second.step_index(), cut);
    for (std::int64_t i = cut; i < steps; ++i) second.step();
    EXPECT_EQ(sim::state_hash(second.state()), sim::state_hash(whole.state())) << scene;
    EXPECT_EQ(second.captures(), whole.captures());
  }
}

TEST(Checkpoint, RefusesCorruptTruncatedAndForeignFiles) {
  sim::Simulation a(test::repo_scene("thesis/forage_49.toml", {"scene.duration=3"}));
  a.step();
  const std::string good = sim::checkpoint_bytes(a, some_progress(), "");
  ASSERT_EQ(error_of(good), "");

  std::string flipped = good;
  flipped[flipped.size() / 2] ^= 0x20;
  EXPECT_EQ(error_of(flipped), "ck.bin: checkpoint checksum mismatch (the file is corrupt)");

  EXPECT_NE(error_of(good.substr(0, good.size() - 10)).find("ck.bin: checkpoint is truncated"), std::string::npos);
  EXPECT_EQ(error_of(good.substr(0, 12)), "ck.bin: checkpoint is truncated");
  EXPECT_EQ(error_of("[scene]\ndt = 0.3\n"), "ck.bin: not a shoal checkpoint (wrong magic bytes)");
  EXPECT_EQ(error_of(""), "ck.bin: not a shoal checkpoint (wrong magic bytes)");

  std::string future = good;
  future[8] = 3;  // format version 3
  EXPECT_EQ(error_of(future), "ck.bin: checkpoint format version 3, this shoal reads version 2");
  std::string old = good;
  old[8] = 1;  // version 1: no run id, no output hashes (the format before runs were bound to their folder)
  EXPECT_EQ(error_of(old), "ck.bin: checkpoint format version 1, this shoal reads version 2");
}

TEST(Checkpoint, RefusesACheckpointOfAnotherScene) {
  sim::Simulation a(test::repo_scene("thesis/forage_49.toml", {"scene.duration=3"}));
  a.step();
  const sim::Checkpoint c = sim::parse_checkpoint(sim::checkpoint_bytes(a, with_run_id(), ""), "ck.bin");
  sim::Simulation other(test::repo_scene("thesis/forage_49.toml", {"fleet.count=50"}));
  try {
    sim::restore_simulation(other, c, "ck.bin");
    FAIL() << "restored into a fleet of another size";
  } catch (const sim::CheckpointError& e) {
    EXPECT_STREQ(e.what(), "ck.bin: checkpoint does not fit its scene: 49 agents, the scene has 50");
  }
}

// The memory estimate that refuses oversized scenes covers what a simulation really holds.
TEST(Checkpoint, MemoryEstimateCoversTheSimulation) {
  for (const std::vector<std::string>& sets :
       {std::vector<std::string>{"fleet.count=5000"},
        std::vector<std::string>{"fleet.count=5000", "navigation.n_max=32"},
        std::vector<std::string>{"fleet.count=3000", "navigation.enabled=false", "predator.enabled=false"}}) {
    const sim::Scene s = test::repo_scene("thesis/predator_q1_49.toml", sets);
    sim::Simulation run(s);
    const auto n = static_cast<std::uint64_t>(s.agent_count());
    const std::uint64_t est = sim::estimated_bytes_per_agent(s.params) * n;
    EXPECT_GE(est, run.bytes()) << sets.back();
    EXPECT_LE(est, 3 * run.bytes()) << sets.back();
    EXPECT_GE(sim::estimated_memory_bytes(s.params), est);
  }
}
