// The steps shared by the CPU backend and the MPI domains (sim/substeps.hpp, sim/navigator.hpp)
// with a fleet split into parts (sim/fleet_parts.hpp): what another part reports through the
// reductions reaches this part as one process would have it (another part's flag stops the
// predator, and with the plain kernels every agent, at that substep; the fleet's target and
// captures are the reductions'), and the captures change only the agents the part counts. The
// MPI runs (tests/mpi_run.sh) check the same end to end against one process.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <limits>
#include <vector>

#include "kernels/agent_math.hpp"
#include "kernels/capture_agent.hpp"
#include "kernels/types.hpp"
#include "sim/fleet_parts.hpp"
#include "sim/grid_buffers.hpp"
#include "sim/initial_state.hpp"
#include "sim/navigator.hpp"
#include "sim/state_hash.hpp"
#include "sim/substeps.hpp"
#include "support.hpp"

using namespace shoal;

namespace {

constexpr auto kCaptured = static_cast<std::uint8_t>(kernels::Mode::kCaptured);

// Another part that raised a flag at substep `at`, and a fixed target and extra captures
// elsewhere; it counts the reductions it is asked for. `per_substep`: the plain kernels reduce
// after every substep, and the other part reports its flag in the reduction of that substep.
struct OtherPart final : sim::FleetParts {
  int at = -1;
  bool per_substep = false;
  sim::PredatorTarget theirs;
  std::int64_t their_captures = 0;
  int flag_calls = 0;
  sim::PredatorTarget mine;
  std::int64_t my_captures = -1;

  int first_flagged_substep(int m) override {
    const int theirs_now = !per_substep || flag_calls == at ? at : -1;
    ++flag_calls;
    if (m < 0) return theirs_now;
    return theirs_now < 0 ? m : std::min(m, theirs_now);
  }
  sim::PredatorTarget nearest(const sim::PredatorTarget& m) override {
    mine = m;
    return theirs;
  }
  std::int64_t captures(std::int64_t m) override {
    my_captures = m;
    return m + their_captures;
  }
};

sim::FleetState fleet_of(const sim::Scene& scene) {
  sim::FleetState s;
  sim::initialize_fleet(scene.params, s);
  return s;
}

// The initial state after the first navigation step: references and the predator's set.
sim::FleetState navigated(const sim::Scene& scene) {
  sim::FleetState s = fleet_of(scene);
  sim::Navigator nav(scene.params, s.n);
  std::int64_t captures = 0;
  nav.navigate(s, 0, captures);
  return s;
}

bool same_predator(const sim::PredatorState& a, const sim::PredatorState& b) {
  bool same = a.active == b.active && a.target == b.target;
  sim::PredatorState::for_each_field(a, [&](const sim::ColumnInfo& c, const double& f) {
    double g = 0;
    sim::PredatorState::for_each_field(b, [&](const sim::ColumnInfo& d, const double& v) {
      if (c.name == d.name) g = v;
    });
    same = same && std::memcmp(&f, &g, sizeof f) == 0;
  });
  return same;
}

}  // namespace

TEST(FleetParts, AnotherPartsFlagStopsThePredatorThereAndTheFusedAgentsGoOn) {
  // Backstepping on the zero-order hold: agents never wait for each other within a call (an
  // agent stops only at its own flag), so this part's agents run all k substeps; the predator
  // stops with the fleet. One reduction a call.
  const sim::Scene scene = test::repo_scene("thesis/predator_q1_49.toml");
  const sim::FleetSubsteps substeps(scene.params);
  const int k = static_cast<int>(scene.params.scene.substeps);
  sim::FleetState split = navigated(scene), whole = split, stopped = split;
  ASSERT_TRUE(split.predator.active);
  ASSERT_GT(split.predator.vd, 0.0);
  OtherPart other;
  other.at = 4;
  EXPECT_EQ(substeps.advance(split, k, true, &other), 4);
  EXPECT_EQ(other.flag_calls, 1);
  EXPECT_EQ(substeps.advance(whole, k, true), -1);
  sim::FleetState agents_only = split;
  agents_only.predator = whole.predator;
  EXPECT_EQ(sim::state_hash(agents_only), sim::state_hash(whole)) << "this part's agents ran all k substeps";
  sim::predator_substeps(stopped.predator, substeps.control(), k, 4);
  EXPECT_TRUE(same_predator(split.predator, stopped.predator)) << "the predator ran 5 substeps";
  EXPECT_FALSE(same_predator(split.predator, whole.predator));
}

TEST(FleetParts, AnotherPartsFlagStopsEveryAgentAfterThatSubstepWithThePlainKernels) {
  // RK4: the plain loop, one reduction a substep; every agent and the predator stop after the
  // substep in which any part flagged, as k = 5 substeps of the whole fleet.
  const sim::Scene scene = test::repo_scene("thesis/predator_q1_49.toml", {"scene.integrator=rk4"});
  const sim::FleetSubsteps substeps(scene.params);
  sim::FleetState split = navigated(scene), five = split, whole = split;
  OtherPart other;
  other.at = 4;
  other.per_substep = true;
  const int k = static_cast<int>(scene.params.scene.substeps);
  EXPECT_EQ(substeps.advance(split, k, true, &other), 4);
  EXPECT_EQ(other.flag_calls, 5);
  EXPECT_EQ(substeps.advance(five, 5, true), -1);
  EXPECT_EQ(sim::state_hash(split), sim::state_hash(five));
  EXPECT_TRUE(same_predator(split.predator, five.predator));
  EXPECT_EQ(substeps.advance(whole, k, true), -1);
  EXPECT_NE(sim::state_hash(split), sim::state_hash(whole));
}

TEST(FleetParts, CapturesChangeOnlyTheCountedAgentsAndCountEachOnce) {
  // Agents at 0.5, 0.9, 1.0 (the edge is in reach), 1.1 and 3 m from a predator at the origin,
  // and an inactive one at 0.2 m (not in the cell list); agent 1 is another part's.
  const std::vector<double> x{0.5, 0.0, -1.0, 0.0, 3.0, 0.2}, y{0.0, 0.9, 0.0, -1.1, 0.0, 0.0};
  const std::vector<std::uint8_t> active{1, 1, 1, 1, 1, 0}, counted{1, 0, 1, 1, 1, 1};
  sim::GridBuffers buffers(x.size());
  const kernels::GridView g = buffers.build(2.0, x, y, active);
  sim::SceneParams p;
  p.predator.capture_radius = 1.0;
  p.predator.remove_captured = false;
  std::vector<std::uint8_t> caught(x.size(), 0), mode(x.size(), 0);
  EXPECT_EQ(sim::capture_agents(p, g, 0.0, 0.0, caught, mode, counted), 2);
  EXPECT_EQ(caught, (std::vector<std::uint8_t>{1, 0, 1, 0, 0, 0}));
  EXPECT_EQ(mode, std::vector<std::uint8_t>(x.size(), 0)) << "kept in the loop";
  EXPECT_EQ(sim::capture_agents(p, g, 0.0, 0.0, caught, mode, counted), 0) << "each counts once";
  p.predator.remove_captured = true;
  EXPECT_EQ(sim::capture_agents(p, g, 0.0, 0.0, caught, mode, counted), 0);
  EXPECT_EQ(mode, (std::vector<std::uint8_t>{kCaptured, 0, kCaptured, 0, 0, 0}));
  EXPECT_EQ(sim::capture_agents(p, g, 0.0, 0.0, caught, mode), 1) << "without a mask, agent 1 too";
  EXPECT_EQ(caught, (std::vector<std::uint8_t>{1, 1, 1, 0, 0, 0}));
  // The rule itself: a NaN distance is never in reach.
  int c = 0, m = 0;
  EXPECT_EQ(kernels::capture_agent(std::numeric_limits<double>::quiet_NaN(), 1.0, 1, c, m), 0);
  EXPECT_EQ(c, 0);
  EXPECT_EQ(m, 0);
}

TEST(FleetParts, ThePredatorsTargetAndCapturesAreTheReductions) {
  // The predator chases what the reduction chose (here an agent of another part), at its
  // position; the captures are the reduction's; the part offered its own nearest agent.
  const sim::Scene scene = test::repo_scene("thesis/predator_q1_49.toml", {"predator.target_estimate=truth"});
  sim::FleetState alone = fleet_of(scene), split = alone;
  sim::Navigator a(scene.params, alone.n), b(scene.params, split.n);
  std::int64_t captures_alone = 0, captures_split = 0;
  a.navigate(alone, 0, captures_alone);
  OtherPart other;
  const sim::PredatorState& q = split.predator;
  other.theirs = {0.25, 1000, q.x + 3.0, q.y + 4.0};
  other.their_captures = 7;
  b.navigate(split, 0, captures_split, {}, &other);
  EXPECT_EQ(captures_split, captures_alone + 7);
  EXPECT_EQ(other.my_captures, captures_alone);
  EXPECT_EQ(other.mine.id, alone.predator.target) << "this part's own nearest agent, offered";
  ASSERT_GE(other.mine.id, 0);
  EXPECT_EQ(other.mine.x, alone.x[static_cast<std::size_t>(other.mine.id)]);
  EXPECT_EQ(split.predator.target, 1000);
  EXPECT_EQ(split.predator.thetad, kernels::atan2_poly(4.0, 3.0));
  other.theirs = {};  // no part has an active agent: no target, the predator holds its heading
  b.navigate(split, 1, captures_split, {}, &other);
  EXPECT_EQ(split.predator.target, -1);
  EXPECT_EQ(split.predator.vd, 0.0);
}
