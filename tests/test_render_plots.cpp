// Plots from fixture CSVs: the expected PNGs appear (real images with ink on them), no temporary
// file survives, a run without agents.csv skips the snapshots with a note, and a missing or
// failing gnuplot or a malformed CSV is one RenderError with no PNG left behind.
#include <gtest/gtest.h>

#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "render/plots.hpp"
#include "render/render_error.hpp"

#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#include <stb/stb_image.h>

namespace shoal {
namespace {

namespace fs = std::filesystem;

class RenderPlots : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("shoal-render-plots-" + std::to_string(getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    unsetenv(render::kGnuplotEnv);
  }
  void TearDown() override {
    unsetenv(render::kGnuplotEnv);
    fs::remove_all(dir_);
  }

  // agents.csv of `agents` agents over `steps` rows each; single = tracking a straight line.
  void write_agents(int agents, int steps) {
    std::ofstream o(dir_ / "agents.csv");
    o << "step,t,id,x,y,theta,u1,u2,xd,yd,thetad,vd,wd,zx,zy,ztheta,mode\n";
    for (int s = 0; s < steps; ++s)
      for (int i = 0; i < agents; ++i) {
        const double t = 0.3 * s, e = std::exp(-t);
        const double x = 4.0 * (i % 7) + t + 2 * e, y = 4.0 * (i / 7) + 0.5 * t - e, th = 0.4 + 0.3 * e;
        o << s << ',' << t << ',' << i << ',' << x << ',' << y << ',' << th << ',' << 1 + e << ',' << -e << ',' << t
          << ',' << 0.5 * t << ',' << 0.4 << ",1.0,0.0," << 2 * e << ',' << -e << ',' << 0.3 * e << ','
          << (s > steps / 2 && i % 3 == 0 ? 1 : (i == 5 && s > steps - 3 ? 2 : 0)) << '\n';
      }
  }
  void write_metrics(int steps, bool drop_a_column = false) {
    std::ofstream o(dir_ / "metrics.csv");
    o << "step,t,centroid_food_dist,reach_fraction,min_pair_dist,close_pairs,spacing_error,components,polarization,"
         "forage,evade,captured,min_predator_dist,captures,rms_zx,rms_zy"
      << (drop_a_column ? "" : ",rms_ztheta") << "\n";
    for (int s = 0; s < steps; ++s) {
      const double t = 0.3 * s;
      o << s << ',' << t << ',' << 100 - 3 * t << ',' << std::min(1.0, t / 10) << ',' << 2 + std::sin(t) << ',' << s % 3
        << ',' << 0.5 * std::exp(-t) << ',' << 1 + (s > 10) << ',' << 0.9 << ',' << 40 - s / 4 << ',' << s / 4 << ','
        << s / 10 << ',' << 20 - 0.1 * s << ',' << s / 10 << ',' << 0.1 << ',' << 0.2;
      if (!drop_a_column) o << ',' << 0.05;
      o << '\n';
    }
  }
  void write_predator(int steps) {
    std::ofstream o(dir_ / "predator.csv");
    o << "step,t,x,y,theta,xd,yd\n";
    for (int s = 0; s < steps; ++s) o << s << ',' << 0.3 * s << ',' << 50 - s << ',' << 50 - s << ",-2.3,0,0\n";
  }
  // A real PNG of the given size with at least `min_ink` non-white pixels.
  void expect_png(const fs::path& p, int min_ink = 5000) {
    int w = 0, h = 0, ch = 0;
    unsigned char* img = stbi_load(p.c_str(), &w, &h, &ch, 3);
    ASSERT_NE(img, nullptr) << p;
    EXPECT_GE(w, 800);
    EXPECT_GE(h, 600);
    int ink = 0;
    for (int i = 0; i < w * h; ++i) ink += img[3 * i] < 200 || img[3 * i + 1] < 200 || img[3 * i + 2] < 200;
    stbi_image_free(img);
    EXPECT_GT(ink, min_ink) << p;
  }
  // Only the fixture CSVs and the named PNGs are in the run folder.
  void expect_only(std::vector<std::string> pngs) {
    for (const auto& e : fs::directory_iterator(dir_)) {
      const std::string name = e.path().filename().string();
      if (name.ends_with(".csv")) continue;
      EXPECT_NE(std::find(pngs.begin(), pngs.end(), name), pngs.end()) << "unexpected " << name;
    }
    for (const auto& n : pngs) EXPECT_TRUE(fs::exists(dir_ / n)) << n;
  }
  fs::path dir_;
};

sim::SceneParams single_scene() {
  sim::SceneParams p;
  p.scene.name = "single_q1";
  p.navigation.enabled = false;
  return p;
}

sim::SceneParams fleet_scene(bool predator) {
  sim::SceneParams p;
  p.scene.name = "fleet_49";
  p.predator.enabled = predator;
  return p;
}

TEST_F(RenderPlots, SingleAgentTrackingFigures) {
  write_agents(1, 120);
  const auto files = render::write_plots(dir_, single_scene());
  EXPECT_EQ(files.size(), 3u);
  expect_only({"plot_trajectory.png", "plot_errors.png", "plot_inputs.png"});
  for (const char* n : {"plot_trajectory.png", "plot_errors.png", "plot_inputs.png"}) expect_png(dir_ / n);
}

TEST_F(RenderPlots, SeveralTrackedAgentsGetOneCurveEach) {
  write_agents(3, 60);
  EXPECT_EQ(render::write_plots(dir_, single_scene()).size(), 3u);
  expect_only({"plot_trajectory.png", "plot_errors.png", "plot_inputs.png"});
}

TEST_F(RenderPlots, FleetSnapshotsAndMetrics) {
  write_agents(21, 40);
  write_metrics(40);
  write_predator(40);
  const auto files = render::write_plots(dir_, fleet_scene(true));
  EXPECT_EQ(files.size(), 2u);
  expect_only({"plot_snapshots.png", "plot_metrics.png"});
  expect_png(dir_ / "plot_snapshots.png");
  expect_png(dir_ / "plot_metrics.png");
}

TEST_F(RenderPlots, FleetWithoutAgentsCsvSkipsSnapshotsWithANote) {
  write_metrics(40);
  ::testing::internal::CaptureStderr();
  const auto files = render::write_plots(dir_, fleet_scene(false));
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(files.size(), 1u);
  expect_only({"plot_metrics.png"});
  EXPECT_NE(err.find("snapshot plot skipped"), std::string::npos) << err;
}

TEST_F(RenderPlots, MissingGnuplotIsOneClearError) {
  write_agents(1, 20);
  setenv(render::kGnuplotEnv, "/nonexistent/gnuplot", 1);
  try {
    render::write_plots(dir_, single_scene());
    FAIL() << "expected RenderError";
  } catch (const render::RenderError& e) {
    EXPECT_NE(std::string(e.what()).find("gnuplot not found"), std::string::npos) << e.what();
  }
  expect_only({});
}

TEST_F(RenderPlots, FailingGnuplotIsOneClearError) {
  write_agents(1, 20);
  setenv(render::kGnuplotEnv, "false", 1);
  try {
    render::write_plots(dir_, single_scene());
    FAIL() << "expected RenderError";
  } catch (const render::RenderError& e) {
    EXPECT_NE(std::string(e.what()).find("gnuplot failed (exit status 1)"), std::string::npos) << e.what();
  }
  expect_only({});
}

TEST_F(RenderPlots, MissingColumnNamesFileAndColumn) {
  write_metrics(10, /*drop_a_column=*/true);
  try {
    render::write_plots(dir_, fleet_scene(false));
    FAIL() << "expected RenderError";
  } catch (const render::RenderError& e) {
    EXPECT_NE(std::string(e.what()).find("metrics.csv has no column 'rms_ztheta'"), std::string::npos) << e.what();
  }
  expect_only({});
}

}  // namespace
}  // namespace shoal
