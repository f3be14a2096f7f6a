// Sweep plans: expansion (grid product, zipped lists, seeds innermost), the one-line refusals of
// a bad plan, the metrics taken from metrics.csv and the summary's mean and 95% interval.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "sweep/sweep_plan.hpp"
#include "sweep/sweep_summary.hpp"

namespace fs = std::filesystem;
using namespace shoal::sim;

namespace {

const fs::path kThesis = fs::path(SHOAL_SOURCE_DIR) / "scenes" / "thesis";

SweepPlan parse(const std::string& text) { return parse_sweep_plan(text, "plan.toml", kThesis); }

std::string refusal(const std::string& text) {
  try {
    parse(text);
  } catch (const SceneError& e) {
    return e.what();
  }
  return "(accepted)";
}

const std::string kHead = "[sweep]\nscene = \"predator_q1_49.toml\"\nseeds = [1, 2]\n";

}  // namespace

TEST(SweepPlan, GridTimesZipTimesSeedsInFileOrder) {
  const SweepPlan p = parse(kHead +
                            "[set]\nscene.duration = 3.0\n"
                            "[grid]\npredator.speed_factor = [1.2, 2]\nnavigation.n_max = [4, 5, 6]\n"
                            "[zip]\nfood.x = [100.0, 118.0]\nfood.y = [90, 118]\n");
  ASSERT_EQ(p.varied.size(), 4u);
  EXPECT_EQ(p.varied[0].key, "predator.speed_factor");
  EXPECT_EQ(p.varied[1].key, "navigation.n_max");
  EXPECT_EQ(p.varied[2].key, "food.x");
  EXPECT_TRUE(p.varied[3].zipped);
  EXPECT_EQ(p.points, 2 * 3 * 2);
  ASSERT_EQ(p.members.size(), 24u);
  // Seeds fastest, then the zipped lists, then the last grid axis.
  const SweepMember& m = p.members[2 * 3 + 1];  // point 3, seed 2
  EXPECT_EQ(m.point, 3);
  EXPECT_EQ(m.seed, 2);
  EXPECT_EQ(m.labels, (std::vector<std::string>{"1.2", "5", "118", "118"}));
  EXPECT_EQ(m.overrides, (std::vector<std::string>{"scene.duration=3", "predator.speed_factor=1.2",
                                                   "navigation.n_max=5", "food.x=118", "food.y=118", "scene.seed=2"}));
  EXPECT_EQ(p.members.back().labels, (std::vector<std::string>{"2", "6", "118", "118"}));
  EXPECT_EQ(point_label(p, m), "predator.speed_factor=1.2, navigation.n_max=5, food.x=118, food.y=118");
  EXPECT_EQ(member_name(7, 24), "member-0007");
  EXPECT_EQ(member_name(7, 123456), "member-000007");
}

TEST(SweepPlan, EveryRepositoryPlanLoads) {
  int count = 0;
  for (const auto& e : fs::directory_iterator(fs::path(SHOAL_SOURCE_DIR) / "scenes" / "sweeps")) {
    if (e.path().extension() != ".toml") continue;
    EXPECT_NO_THROW(load_sweep_plan(e.path())) << e.path();
    ++count;
  }
  EXPECT_GE(count, 1);
  const SweepPlan p = load_sweep_plan(fs::path(SHOAL_SOURCE_DIR) / "scenes" / "sweeps" / "predator_speed.toml");
  EXPECT_EQ(p.members.size(), 24u);
  EXPECT_EQ(p.checkpoint_every, 100);
}

TEST(SweepPlan, KeysMaySpellTheirSectionThreeWays) {
  const SweepPlan a = parse(kHead + "[grid]\npredator.speed_factor = [1.2, 2]\n");
  const SweepPlan b = parse(kHead + "[grid.predator]\nspeed_factor = [1.2, 2]\n");
  const SweepPlan c = parse(kHead + "[grid]\n\"predator.speed_factor\" = [1.2, 2]\n");
  for (const SweepPlan* p : {&b, &c}) {
    ASSERT_EQ(p->varied.size(), 1u);
    EXPECT_EQ(p->varied[0].key, a.varied[0].key);
    EXPECT_EQ(p->members.size(), a.members.size());
  }
}

TEST(SweepPlan, SeedsAsARangeAndStringsQuotedForSet) {
  const SweepPlan p = parse(
      "[sweep]\nscene = \"predator_q1_49.toml\"\nseeds = { first = 10, count = 3 }\n"
      "[grid]\nnavigation.weights = [\"uniform\", \"metropolis\"]\n");
  EXPECT_EQ(p.seeds, (std::vector<std::int64_t>{10, 11, 12}));
  EXPECT_EQ(p.members.size(), 6u);
  EXPECT_EQ(p.members[3].overrides[0], "navigation.weights=\"metropolis\"");
  EXPECT_EQ(p.members[3].labels[0], "metropolis");
  EXPECT_EQ(p.name, "plan");
  const SweepPlan q = parse(kHead);  // seeds only: one point
  EXPECT_EQ(q.points, 1);
  EXPECT_EQ(q.members.size(), 2u);
}

TEST(SweepPlan, BadPlansAreOneLineNamingFileLineAndKey) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {kHead + "[grid]\npredator.speed_factr = [1]\n",
       "plan.toml:5: grid.predator.speed_factr: not a scene key (see shoal keys)"},
      {kHead + "[grid]\npredator.speed_factor = []\n", "plan.toml:5: grid.predator.speed_factor: empty list"},
      {kHead + "[grid]\npredator.speed_factor = [1.5, -1]\n",
       "plan.toml:5: grid.predator.speed_factor[1]: must be in (0, 100], got -1"},
      {kHead + "[grid]\nnavigation.n_max = [4, 4.5]\n",
       "plan.toml:5: grid.navigation.n_max[1]: expected an integer, got a float"},
      {kHead + "[grid]\npredator.speed_factor = 1.5\n",
       "plan.toml:5: grid.predator.speed_factor: expected a list of values, got a float"},
      {kHead + "[grid]\npredator.speed_factor = [1.5, 1.5]\n",
       "plan.toml:5: grid.predator.speed_factor[1]: value 1.5 given twice"},
      {kHead + "[grid]\nscene.integrator = [\"zoh\", \"euler\"]\n",
       "plan.toml:5: grid.scene.integrator[1]: must be one of zoh|rk4, got \"euler\""},
      {kHead + "[grid]\nscene.seed = [1, 2]\n", "plan.toml:5: grid.scene.seed: give the seeds as sweep.seeds"},
      {kHead + "[set]\nfood.x = 1\n[grid]\nfood.x = [1, 2]\n",
       "plan.toml:7: grid.food.x: food.x is already set or varied in this plan"},
      {kHead + "[set]\nfood.x = [1, 2]\n",
       "plan.toml:5: set.food.x: a list: vary it in [grid] or [zip]; [set] takes one value"},
      {kHead + "[zip]\nfood.x = [1, 2]\nfood.y = [1, 2, 3]\n",
       "plan.toml:6: zip.food.y: 3 values, but zip.food.x has 2 (zipped lists have equal lengths)"},
      {kHead + "[grids]\nfood.x = [1]\n",
       "plan.toml:4: grids: unknown key (a plan has [sweep], [set], [grid] and [zip])"},
      {kHead + "jobs = 2\n", "plan.toml:4: sweep.jobs: unknown key (scene, seeds, name, checkpoint_every)"},
      {"[sweep]\nscene = \"predator_q1_49.toml\"\nseeds = []\n", "plan.toml:3: sweep.seeds: empty list"},
      {"[sweep]\nscene = \"predator_q1_49.toml\"\nseeds = [1, 1]\n", "plan.toml:3: sweep.seeds[1]: seed 1 given twice"},
      {"[sweep]\nscene = \"predator_q1_49.toml\"\nseeds = [-1]\n",
       "plan.toml:3: sweep.seeds[0]: must be in [0, 9007199254740992], got -1"},
      {"[sweep]\nscene = \"predator_q1_49.toml\"\n",
       "plan.toml:1: sweep.seeds: missing (a list of seeds, or { first, count })"},
      {"[sweep]\nseeds = [1]\n", "plan.toml:1: sweep.scene: missing (the base scene file)"},
      {"[sweep]\nscene = \"nope.toml\"\nseeds = [1]\n",
       "plan.toml:2: sweep.scene: " + (kThesis / "nope.toml").string() + ": no such scene file"},
      {"[sweep]\nscene = \"predator_q1_49.toml\"\nseeds = { first = 1, count = 0 }\n",
       "plan.toml:3: sweep.seeds.count: must be in [1, 100000], got 0"},
      {kHead + "[grid]\nvideo.frames_per_step = [1, 7]\n",
       "plan.toml: point 1 (video.frames_per_step=7): --set video.frames_per_step=7: video.frames_per_step (7) "
       "must divide scene.substeps (30)"},
      {kHead + "[grid]\nfood.x = [1, 2]\nfood.y = { a = [1] }\n",
       "plan.toml:6: grid.food.y.a: not a scene key (see shoal keys)"},
      {"[sweep]\nscene = \"predator_q1_49.toml\"\nseeds = [1\n", "plan.toml:3:12: TOML syntax error: ..."},
      {kHead + "[grid]\nfood.x = [1, 2]\n[grid.food]\nz = [1]\n", "plan.toml:6:1: TOML syntax error: ..."},
  };
  for (const auto& [text, want] : cases) {
    const std::string got = refusal(text);
    if (want.ends_with("..."))
      EXPECT_EQ(got.rfind(want.substr(0, want.size() - 3), 0), 0u) << text << "\n" << got;
    else
      EXPECT_EQ(got, want) << text;
    EXPECT_EQ(got.find('\n'), std::string::npos) << got;
  }
  // Too many members, before any is expanded.
  EXPECT_EQ(refusal("[sweep]\nscene = \"predator_q1_49.toml\"\nseeds = { first = 1, count = 1000 }\n"
                    "[grid]\nfood.x = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]\nfood.y = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]\n"),
            "plan.toml: the plan expands to 110000 members, more than 100000");
}

TEST(SweepSummary, MetricsComeFromMetricsCsv) {
  const fs::path f = fs::temp_directory_path() / ("shoal_sweep_metrics_" + std::to_string(::getpid()) + ".csv");
  std::ofstream(f) << "step,t,centroid_food_dist,reach_fraction,min_pair_dist,close_pairs,spacing_error,components,"
                      "polarization,forage,evade,captured,min_predator_dist,captures,rms_zx,rms_zy,rms_ztheta\n"
                      "1,0.3,50,0.5,2.5,0,0.1,2,0.9,49,0,0,,0,0.1,0.2,0.3\n"
                      "2,0.6,40,0.92,,0,0.2,3,0.8,49,0,0,7.5,1,0.4,0.5,0.6\n"
                      "3,0.9,30,0.95,1.5,0,0.3,1,0.7,48,0,1,9,2,0.7,0.8,0.9\n";
  const std::vector<double> m = member_metrics(f);
  ASSERT_EQ(m.size(), kSweepMetrics.size());
  const std::vector<double> want = {3, 0.6, 2, 1.5, 7.5, 0.95, 30, 0.7, 0.3, 3, 0.7, 0.8, 0.9};
  for (std::size_t i = 0; i < want.size(); ++i) EXPECT_EQ(m[i], want[i]) << kSweepMetrics[i];
  std::ofstream(f) << "step,t\n";
  EXPECT_THROW(member_metrics(f), std::runtime_error);
  fs::remove(f);
}

TEST(SweepSummary, MeanAndStudentIntervalPerPoint) {
  EXPECT_DOUBLE_EQ(student_t975(1), 12.706);
  EXPECT_DOUBLE_EQ(student_t975(30), 2.042);
  EXPECT_NEAR(student_t975(60), 2.000298, 1e-4);
  EXPECT_NEAR(student_t975(1000000), 1.959964, 1e-5);
  const SweepPlan p = parse("[sweep]\nscene = \"predator_q1_49.toml\"\nseeds = [1, 2, 3]\n[grid]\nfood.x = [1, 2]\n");
  std::vector<MemberRecord> r(6);
  const double reach[6] = {10, 12, 14, 20, NAN, 0};
  for (std::size_t i = 0; i < 6; ++i) {
    r[i].status = i == 5 ? "failed" : "complete";
    r[i].metrics.assign(kSweepMetrics.size(), 1.0);
    r[i].metrics[1] = reach[i];
  }
  const std::vector<PointSummary> s = summarize(p, r);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].complete, 3);
  EXPECT_EQ(s[0].metrics[1].n, 3);
  EXPECT_DOUBLE_EQ(s[0].metrics[1].mean, 12);
  EXPECT_NEAR(s[0].metrics[1].hi - 12, 4.303 * 2 / std::sqrt(3.0), 1e-12);  // s = 2
  EXPECT_EQ(s[1].complete, 2);
  EXPECT_EQ(s[1].metrics[1].n, 1);  // NaN and the failed member left out
  EXPECT_TRUE(std::isnan(s[1].metrics[1].lo));
  const std::string runs = runs_csv(p, r);
  EXPECT_EQ(runs.substr(0, runs.find('\n')),
            "member,folder,food.x,seed,status,exit_code,wall_s,steps,reach_time,captures,min_separation,"
            "min_predator_dist,final_reach_fraction,final_centroid_dist,final_polarization,final_spacing_error,"
            "max_components,final_rms_zx,final_rms_zy,final_rms_ztheta,error");
  const std::string summary = summary_csv(p, r);
  EXPECT_NE(summary.find("\n1,2,3,2,2,1,1,1,1,20,,,"), std::string::npos) << summary;
}
