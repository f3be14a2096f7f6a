// The thesis fleet scenes (s6.3) end to end: foraging, evasion, regrouping, and the 1e6 scene.
#include <gtest/gtest.h>

#include <cmath>

#include "kernels/types.hpp"
#include "sim/metrics.hpp"
#include "sim/simulation.hpp"
#include "support.hpp"

using namespace shoal;
using kernels::Mode;

namespace {

// What a whole run showed.
struct Story {
  sim::StepMetrics last;
  double min_pair = 1e300;
  std::int64_t max_components = 0, max_evading = 0, entered = 0, left = 0;
};

Story run(const std::string& scene, const std::vector<std::string>& sets = {}) {
  sim::Simulation s(test::repo_scene(scene, sets));
  Story st;
  std::vector<std::uint8_t> before(s.state().mode.begin(), s.state().mode.end());
  for (std::int64_t i = 0; i < s.scene().steps(); ++i) {
    s.step();
    const sim::StepMetrics m = sim::compute_metrics(s);
    if (!std::isnan(m.min_pair_dist)) st.min_pair = std::min(st.min_pair, m.min_pair_dist);
    st.max_components = std::max(st.max_components, m.components);
    st.max_evading = std::max(st.max_evading, m.evade);
    for (std::size_t k = 0; k < s.state().n; ++k) {
      const auto now = s.state().mode[k];
      if (before[k] == static_cast<std::uint8_t>(Mode::kForage) && now == static_cast<std::uint8_t>(Mode::kEvade)) ++st.entered;
      if (before[k] == static_cast<std::uint8_t>(Mode::kEvade) && now == static_cast<std::uint8_t>(Mode::kForage)) ++st.left;
      before[k] = now;
    }
    st.last = m;
  }
  return st;
}

}  // namespace

TEST(ThesisFleet, Forage49ReachesTheFoodAsOneGroup) {
  const Story st = run("thesis/forage_49.toml");
  EXPECT_LT(st.last.centroid_food_dist, 10.0);
  EXPECT_GE(st.last.reach_fraction, 0.9);
  EXPECT_EQ(st.max_components, 1);
  EXPECT_EQ(st.max_evading, 0);
  EXPECT_GE(st.min_pair, 1.0);  // no pair closer than 1 m, ever
  RecordProperty("min_pair_dist", std::to_string(st.min_pair));
}

class ThesisPredator : public ::testing::TestWithParam<const char*> {};

TEST_P(ThesisPredator, EvadesRegroupsAndReachesTheFood) {
  const Story st = run(std::string("thesis/") + GetParam() + ".toml");
  EXPECT_GE(st.entered, 5) << "agents should switch to evasion when the predator comes within r_p";
  EXPECT_GE(st.left, 3) << "and return to foraging once out of danger";
  EXPECT_GE(st.max_components, 2) << "the attack splits the fleet";
  EXPECT_LT(st.last.components, st.max_components) << "and the fragments regroup";
  EXPECT_GE(st.last.reach_fraction, 0.9);
  EXPECT_GT(st.min_pair, 0.0);
  RecordProperty("captures", std::to_string(st.last.captures));
  RecordProperty("min_pair_dist", std::to_string(st.min_pair));
}

INSTANTIATE_TEST_SUITE_P(Scenes, ThesisPredator, ::testing::Values("predator_q1_49", "predator_q3_49"));

TEST(ScaleFleet, OneMillionAgentsRunAFewSteps) {
  sim::Simulation s(test::repo_scene("scale/fleet_1m.toml", {"scene.duration=0.9"}));
  ASSERT_EQ(s.state().n, 1000000u);
  for (std::int64_t i = 0; i < s.scene().steps(); ++i) s.step();
  const sim::StepMetrics m = sim::compute_metrics(s);
  EXPECT_EQ(s.step_index(), 3);
  EXPECT_EQ(m.components, 1);
  EXPECT_GT(m.min_pair_dist, 1.0);
  EXPECT_GT(m.polarization, 0.5);  // the lattice sets off towards the food together
  EXPECT_EQ(m.forage, 1000000);
}

TEST(ThesisFleet, TwoUavsEvadeToOppositeSides) {
  // s6.2: the predator passes between the two UAVs; each escapes perpendicular to its approach,
  // to its own side, and the predator keeps after one of them.
  sim::Simulation s(test::repo_scene("thesis/two_uav.toml"));
  double heading[2] = {0, 0};
  bool entered[2] = {false, false};
  for (std::int64_t i = 0; i < s.scene().steps(); ++i) {
    s.step();
    for (std::size_t k = 0; k < 2; ++k) {
      if (!entered[k] && s.state().mode[k] == static_cast<std::uint8_t>(Mode::kEvade)) {
        entered[k] = true;
        heading[k] = s.state().thetad[k];
      }
    }
  }
  ASSERT_TRUE(entered[0] && entered[1]);
  EXPECT_GT(std::fabs(kernels::wrap_angle(heading[0] - heading[1])), 2.0);  // roughly opposite
  EXPECT_GE(s.captures(), 1);
}
