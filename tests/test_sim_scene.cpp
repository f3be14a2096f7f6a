// Scene loading: every repository scene is valid; bad input is refused with one precise line.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "scene/scene.hpp"
#include "scene/scene_schema.hpp"
#include "sim/memory_estimate.hpp"
#include "support.hpp"

using namespace shoal;

namespace {

// The SceneError message for scene text `t` (and overrides), or "" if it loads.
std::string error_of(const std::string& t, const std::vector<std::string>& sets = {}) {
  try {
    sim::parse_scene(t, "bad.toml", sets);
  } catch (const sim::SceneError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Scene, EveryRepositorySceneLoads) {
  int count = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(std::string(SHOAL_SOURCE_DIR) + "/scenes")) {
    if (e.path().extension() != ".toml") continue;
    if (e.path().parent_path().filename() == "sweeps") continue;  // sweep plans: test_sweep_plan
    EXPECT_NO_THROW(sim::load_scene(e.path())) << e.path();
    ++count;
  }
  EXPECT_GE(count, 4);
}

TEST(Scene, ThesisSingleScenesCarryTheTable) {
  const sim::Scene s = test::repo_scene("thesis/single_q3.toml");
  EXPECT_EQ(s.params.agents.size(), 1u);
  EXPECT_DOUBLE_EQ(s.params.agents[0].x, 2.5);
  EXPECT_DOUBLE_EQ(s.params.agents[0].theta_deg, -85.0);
  EXPECT_DOUBLE_EQ(s.params.agents[0].ref_theta_deg, -105.0);
  EXPECT_DOUBLE_EQ(s.params.control.k3, 90.0);
  EXPECT_LE(s.h(), 0.01);
  EXPECT_GE(s.params.scene.duration, 40.0);
  EXPECT_EQ(s.sha256.size(), 64u);
}

TEST(Scene, RejectsUnknownKeysWithFileLineAndKey) {
  EXPECT_EQ(error_of("[scene]\ndt = 0.3\n\n[control]\nk7 = 1.0\n"),
            "bad.toml:5: control.k7: unknown key (did you mean control.k1, control.k2 or control.k3?)");
  EXPECT_EQ(error_of("[contrl]\nk1 = 1.0\n"), "bad.toml:1: [contrl]: unknown section (did you mean [control]?)");
  EXPECT_EQ(error_of("dt = 0.3\n"), "bad.toml:1: dt: keys belong in a [section]");
}

TEST(Scene, RejectsWrongTypes) {
  EXPECT_EQ(error_of("[control]\nk1 = \"fast\"\n"), "bad.toml:2: control.k1: expected a number, got a string");
  EXPECT_EQ(error_of("[scene]\nsubsteps = 2.5\n"), "bad.toml:2: scene.substeps: expected an integer, got a float");
  EXPECT_EQ(error_of("[predator]\nenabled = 1\n"),
            "bad.toml:2: predator.enabled: expected true or false, got an integer");
  EXPECT_EQ(error_of("[control]\nlaw = \"pid\"\n"),
            "bad.toml:2: control.law: must be one of backstepping|feedback_linearization, got \"pid\"");
}

TEST(Scene, RejectsOutOfRangeAndNonFiniteNumbers) {
  EXPECT_EQ(error_of("[scene]\ndt = -0.3\n"), "bad.toml:2: scene.dt: must be in (0, 100], got -0.3");
  EXPECT_EQ(error_of("[scene]\ndt = nan\n"), "bad.toml:2: scene.dt: must be a finite number, got nan");
  EXPECT_EQ(error_of("[food]\nx = inf\n"), "bad.toml:2: food.x: must be a finite number, got inf");
  EXPECT_EQ(error_of("[fleet]\ncount = 0\n"), "bad.toml:2: fleet.count: must be in [1, 1000000000], got 0");
}

TEST(Scene, RejectsSyntaxErrorsWithLineAndColumn) {
  const std::string e = error_of("[scene]\ndt = = 0.3\n");
  EXPECT_EQ(e.rfind("bad.toml:2:", 0), 0u) << e;
  EXPECT_NE(e.find("TOML syntax error"), std::string::npos) << e;
  EXPECT_NE(error_of("[scene]\ndt = 0.3\ndt = 0.4\n").find("bad.toml:3:"), std::string::npos);  // duplicate key
}

TEST(Scene, RejectsBadAgents) {
  EXPECT_EQ(error_of("[fleet]\nlayout = \"list\"\n"),
            "bad.toml:2: fleet.layout = \"list\" needs at least one [[agents]] table");
  const std::string agent =
      "[fleet]\nlayout = \"list\"\n[[agents]]\nx = 0\ny = 0\ntheta_deg = 0\nref_x = 0\nref_y = 0\n"
      "ref_theta_deg = 0\nref_v = 1\n";
  EXPECT_EQ(error_of(agent), "bad.toml:3: agents[0].ref_w: missing");
  EXPECT_EQ(error_of(agent + "ref_w = 0\nspeed = 2\n"), "bad.toml:12: agents[0].speed: unknown key");
  EXPECT_EQ(error_of(agent + "ref_w = nan\n"), "bad.toml:11: agents[0].ref_w: must be a finite number");
}

TEST(Scene, SetOverridesUseTheSameChecks) {
  EXPECT_EQ(error_of("", {"scene.dt=-1"}), "--set scene.dt=-1: must be in (0, 100], got -1");
  EXPECT_EQ(error_of("", {"scene.dt=abc"}), "--set scene.dt=abc: expected a number");
  EXPECT_EQ(error_of("", {"scene.dt=nan"}), "--set scene.dt=nan: must be a finite number, got nan");
  EXPECT_EQ(error_of("", {"control.k9=1"}),
            "--set control.k9=1: unknown key control.k9 (did you mean control.k1, control.k2 or control.k3?)");
  EXPECT_EQ(error_of("", {"scene.substeps=3.5"}), "--set scene.substeps=3.5: expected an integer");
  EXPECT_EQ(error_of("", {"control.law=pid"}),
            "--set control.law=pid: must be one of backstepping|feedback_linearization");
  EXPECT_EQ(error_of("", {"nonsense"}), "--set nonsense: expected KEY=VALUE");
  const sim::Scene s = sim::parse_scene("", "x", {"scene.dt=0.5", "predator.enabled=true", "scene.integrator=rk4"});
  EXPECT_DOUBLE_EQ(s.params.scene.dt, 0.5);
  EXPECT_TRUE(s.params.predator.enabled);
  EXPECT_EQ(s.params.scene.integrator, sim::Integrator::kRk4);
}

TEST(Scene, RefusesFleetsThatCannotFitInMemory) {
  // The scene parses (the scene layer cannot size the state); the size checks after it refuse it,
  // citing the line of fleet.count, before the agents.csv row limit that it also breaks.
  const std::string text = "[fleet]\ncount = 1000000000\n";
  ASSERT_EQ(error_of(text), "");
  std::string e;
  try {
    sim::check_sizes(sim::parse_scene(text, "bad.toml"));
  } catch (const sim::SceneError& x) {
    e = x.what();
  }
  EXPECT_EQ(e.rfind("bad.toml:2: the fleet needs about", 0), 0u) << e;
  EXPECT_NE(e.find("MiB"), std::string::npos) << e;
  try {
    sim::check_sizes(sim::parse_scene("[fleet]\ncount = 200000\n", "bad.toml"));
    e.clear();
  } catch (const sim::SceneError& x) {
    e = x.what();
  }
  EXPECT_EQ(e.rfind("bad.toml:2: output.agents: the fleet has 200000 agents, more than output.agents_max", 0), 0u) << e;
}

TEST(Scene, CrossKeyRules) {
  // A predator without navigation only flies past (s6.1, Fig. 6.1): allowed.
  EXPECT_EQ(error_of("[navigation]\nenabled = false\n[predator]\nenabled = true\n"), "");
  EXPECT_NE(error_of("[scene]\nintegrator = \"rk4\"\n[control]\nlimits = true\n").find("control.limits needs"),
            std::string::npos);
  EXPECT_NE(error_of("[video]\nframes_per_step = 7\n").find("must divide scene.substeps"), std::string::npos);
}

TEST(Scene, ReferencePageMatchesTheCode) {
  std::ifstream in(std::string(SHOAL_SOURCE_DIR) + "/docs/scene-reference.md");
  ASSERT_TRUE(in) << "docs/scene-reference.md missing: regenerate with build/bin/shoal keys --markdown";
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, sim::scene_reference_markdown())
      << "docs/scene-reference.md is stale: build/bin/shoal keys --markdown > docs/scene-reference.md";
}

namespace shoal {
namespace {

std::string scene_error(const std::string& text, const std::vector<std::string>& sets = {}) {
  try {
    sim::parse_scene(text, "s.toml", sets);
  } catch (const sim::SceneError& e) {
    return e.what();
  }
  return "";
}

// A mistyped key names the nearest known ones; one far from every key names none.
TEST(SceneSuggest, UnknownKeysSuggestTheNearest) {
  EXPECT_EQ(scene_error("[navigation]\nrp = 3\n"),
            "s.toml:2: navigation.rp: unknown key (did you mean navigation.r_p?)");
  EXPECT_EQ(scene_error("", {"contrl.k1=2"}), "--set contrl.k1=2: unknown key contrl.k1 (did you mean control.k1?)");
  EXPECT_EQ(scene_error("[scene]\nzzzzzz = 1\n"), "s.toml:2: scene.zzzzzz: unknown key");
  EXPECT_EQ(scene_error("[vidoe]\nfps = 1\n"), "s.toml:1: [vidoe]: unknown section (did you mean [video]?)");
}

// Validation gaps: a video size the encoder cannot take, a key that does not apply to the scene.
TEST(SceneSuggest, OddVideoSizeAndKeysThatDoNotApplyAreErrors) {
  EXPECT_EQ(scene_error("[video]\nwidth = 1281\n"),
            "s.toml:2: video.width and video.height must be even (got 1281x720)");
  EXPECT_EQ(scene_error("", {"video.height=721"}).find("must be even") != std::string::npos, true);
  const std::string list =
      "[fleet]\nlayout = \"list\"\ncount = 10\n[[agents]]\nx = 0\ny = 0\ntheta_deg = 0\nref_x = 0\n"
      "ref_y = 0\nref_theta_deg = 0\nref_v = 1\nref_w = 0\n";
  EXPECT_EQ(scene_error(list),
            "s.toml:3: fleet.count: does not apply to fleet.layout = \"list\" (the fleet is the "
            "[[agents]] tables); remove it or use fleet.layout = \"lattice\"");
  std::string without = list;
  without.erase(without.find("count = 10\n"), 11);
  EXPECT_EQ(scene_error(without), "");
  EXPECT_NE(scene_error(without, {"fleet.spacing=3"}).find("--set fleet.spacing=3: fleet.spacing: does not apply"),
            std::string::npos);
}

}  // namespace
}  // namespace shoal
