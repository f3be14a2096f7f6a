// The command line as users and scripts see it: exit codes, one-line errors, outputs on disk.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "support.hpp"

namespace fs = std::filesystem;
using namespace shoal::test;

namespace {

fs::path temp_dir(const std::string& name) { return fresh_temp_dir("shoal_cli_", name); }

const std::string kQ1 = std::string(SHOAL_SOURCE_DIR) + "/scenes/thesis/single_q1.toml";

}  // namespace

TEST(Cli, HelpAndVersion) {
  EXPECT_EQ(shoal_cli("--help").code, 0);
  const Result v = shoal_cli("--version");
  EXPECT_EQ(v.code, 0);
  EXPECT_EQ(v.out.rfind("shoal ", 0), 0u) << v.out;
}

TEST(Cli, RunWritesEveryOutput) {
  const fs::path d = temp_dir("run");
  const Result r = shoal_cli("run " + kQ1 + " --quiet --no-plots --out " + d.string() + " --set scene.duration=3");
  ASSERT_EQ(r.code, 0) << r.out;
  for (const char* f : {"agents.csv", "metrics.csv", "run.json"}) EXPECT_TRUE(fs::exists(d / f)) << f;
  for (const auto& e : fs::directory_iterator(d)) EXPECT_NE(e.path().extension(), ".partial") << e.path();
  std::ifstream a(d / "agents.csv");
  std::string header;
  std::getline(a, header);
  EXPECT_EQ(header, "step,t,id,x,y,theta,u1,u2,xd,yd,thetad,vd,wd,zx,zy,ztheta,mode");
  const auto j = nlohmann::json::parse(std::ifstream(d / "run.json"));
  EXPECT_EQ(j["status"], "complete");
  EXPECT_EQ(j["scene_sha256"].get<std::string>().size(), 64u);
  EXPECT_EQ(j["parameters"]["scene.duration"], 3.0);
  EXPECT_EQ(j["steps"], 10);
  fs::remove_all(d);
}

TEST(Cli, RefusesToOverwriteResultsWithoutForce) {
  const fs::path d = temp_dir("force");
  ASSERT_EQ(shoal_cli("run " + kQ1 + " --quiet --no-plots --out " + d.string() + " --set scene.duration=1").code, 0);
  const Result again = shoal_cli("run " + kQ1 + " --quiet --no-plots --out " + d.string() + " --set scene.duration=1");
  EXPECT_EQ(again.code, 1);
  EXPECT_NE(again.out.find("not empty (use --force"), std::string::npos) << again.out;
  EXPECT_EQ(
      shoal_cli("run " + kQ1 + " --quiet --no-plots --force --out " + d.string() + " --set scene.duration=1").code, 0);
  fs::remove_all(d);
}

TEST(Cli, BadSceneOrSetIsOneLineAndExitCode2) {
  const fs::path d = temp_dir("bad");
  fs::create_directories(d);
  std::ofstream(d / "bad.toml") << "[scene]\ndt = -0.3\n";
  for (const std::string& args : {"run " + (d / "bad.toml").string(), "validate " + (d / "bad.toml").string(),
                                  "run " + kQ1 + " --set scene.dt=nan", "run " + kQ1 + " --set control.k7=1",
                                  "run " + d.string() + "/missing.toml", "run " + kQ1 + " --threads 0"}) {
    const Result r = shoal_cli(args);
    EXPECT_EQ(r.code, 2) << args << "\n" << r.out;
    EXPECT_EQ(r.out.rfind("shoal: error: ", 0), 0u) << r.out;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  }
  EXPECT_FALSE(fs::exists("runs/unnamed"));
  fs::remove_all(d);
}

TEST(Cli, UnwritableOutputFolderIsAClearError) {
  const Result r = shoal_cli("run " + kQ1 + " --quiet --no-plots --out /proc/shoal_cannot_write_here");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("/proc/shoal_cannot_write_here"), std::string::npos) << r.out;
}

TEST(Cli, ValidatePrintsTheResolvedSize) {
  const Result r = shoal_cli("validate " + kQ1);
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("ok (1 agent, 200 steps"), std::string::npos) << r.out;
}

// shoal plot redraws a finished run's plots from CSV or HDF5, also after --no-plots.
TEST(Cli, PlotRedrawsFromCsvAndHdf5) {
  const std::string predator = std::string(SHOAL_SOURCE_DIR) + "/scenes/thesis/predator_q1_49.toml";
  for (const std::string format : {"csv", "hdf5"}) {
    const fs::path d = temp_dir("plot_" + format);
    ASSERT_EQ(shoal_cli("run " + predator + " --quiet --no-plots --out " + d.string() +
                        " --set scene.duration=6 --set output.format=" + format)
                  .code,
              0);
    EXPECT_FALSE(fs::exists(d / "plot_snapshots.png"));
    const Result r = shoal_cli("plot " + d.string());
    EXPECT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("plot: " + (d / "plot_snapshots.png").string()), std::string::npos) << r.out;
    EXPECT_GT(fs::file_size(d / "plot_snapshots.png"), 10000u);
    EXPECT_GT(fs::file_size(d / "plot_metrics.png"), 10000u);
    fs::remove_all(d);
  }
  const Result missing = shoal_cli("plot /nonexistent/run");
  EXPECT_EQ(missing.code, 2);
  EXPECT_EQ(missing.out, "shoal: error: /nonexistent/run/run.json: cannot open (not a shoal run folder?)\n");
}

// shoal render re-renders a stored run without simulating; bad options are one line, exit 2.
TEST(Cli, RenderReplaysAStoredRun) {
  const fs::path d = temp_dir("render");
  ASSERT_EQ(shoal_cli("run " + kQ1 + " --quiet --no-plots --out " + d.string() +
                      " --set scene.duration=3 "
                      "--set output.format=hdf5 --set video.width=320 --set video.height=240")
                .code,
            0);
  const Result r =
      shoal_cli("render " + d.string() + " --video " + (d / "again.mp4").string() + " --camera fixed --color-by speed");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("(101 frames)"), std::string::npos) << r.out;  // single_q1 writes a row every 0.03 s
  EXPECT_GT(fs::file_size(d / "again.mp4"), 1000u);
  const Result again = shoal_cli("render " + d.string() + " --video " + (d / "again.mp4").string());
  EXPECT_EQ(again.code, 2);
  EXPECT_NE(again.out.find("file exists (use --force"), std::string::npos) << again.out;
  const Result bad = shoal_cli("render " + d.string() + " --video " + (d / "x.mp4").string() + " --color-by colour");
  EXPECT_EQ(bad.code, 2);
  EXPECT_EQ(bad.out,
            "shoal: error: --color-by colour: must be one of "
            "mode|speed|tracking_error|heading|food_estimate_error|predator_estimate_error\n");
  EXPECT_FALSE(fs::exists(d / "x.mp4"));
  fs::remove_all(d);
}

// Colour by estimate error from a stored run: the estimates must be in the trajectory
// (output.estimates = true); without them one line names the fix, exit 2, nothing written.
TEST(Cli, RenderByEstimateErrorNeedsStoredEstimates) {
  const std::string q1 = std::string(SHOAL_SOURCE_DIR) + "/scenes/thesis/predator_q1_49.toml";
  const fs::path d = temp_dir("render_est"), e = temp_dir("render_est2");
  const std::string small = " --quiet --no-plots --set scene.duration=3 --set video.width=320 --set video.height=240";
  ASSERT_EQ(shoal_cli("run " + q1 + small + " --out " + d.string()).code, 0);
  Result r = shoal_cli("render " + d.string() + " --frames " + (d / "f").string() + " --color-by food_estimate_error");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "shoal: error: " + (d / "agents.csv").string() +
                       ": no estimate columns to colour by food_estimate_error (run the scene with --set "
                       "output.estimates=true)\n");
  EXPECT_FALSE(fs::exists(d / "f"));
  ASSERT_EQ(
      shoal_cli("run " + q1 + small + " --out " + e.string() + " --set output.estimates=true --set output.format=hdf5")
          .code,
      0);
  for (const char* by : {"food_estimate_error", "predator_estimate_error"}) {
    const fs::path f = e / by;
    r = shoal_cli("render " + e.string() + " --frames " + f.string() + " --color-by " + by +
                  " --camera action --draw density");
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_TRUE(fs::exists(f / "frame_000010.png")) << by;
  }
  r = shoal_cli("render " + e.string() + " --frames " + (e / "g").string() + " --draw dots");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "shoal: error: --draw dots: must be one of auto|points|density\n");
  r = shoal_cli("render " + e.string() + " --frames " + (e / "g").string() + " --camera chase");
  EXPECT_EQ(r.out, "shoal: error: --camera chase: must be one of fixed|fit|follow|action\n");
  fs::remove_all(d);
  fs::remove_all(e);
}

// The same frames live and replayed, on any thread count: the action camera (smoothed over the
// frames' times), colour by food estimate error and the density field depend only on the frames.
TEST(Cli, LiveAndReplayedFramesAreTheSameOnAnyThreadCount) {
  const std::string q1 = std::string(SHOAL_SOURCE_DIR) + "/scenes/thesis/predator_q1_49.toml";
  for (const char* look : {"--set video.camera=action --set video.color_by=food_estimate_error",
                           "--set video.camera=fit --set video.draw=density"}) {
    const fs::path d = temp_dir("live"), d2 = temp_dir("live2");
    const std::string s =
        std::string(" --quiet --no-plots --set scene.duration=6 --set video.width=320 --set video.height=240 ") + look +
        " --set output.estimates=true";
    ASSERT_EQ(
        shoal_cli("run " + q1 + s + " --out " + d.string() + " --frames " + (d / "live").string() + " --threads 1")
            .code,
        0);
    ASSERT_EQ(
        shoal_cli("run " + q1 + s + " --out " + d2.string() + " --frames " + (d2 / "live").string() + " --threads 2")
            .code,
        0);
    ASSERT_EQ(shoal_cli("render " + d.string() + " --frames " + (d / "again").string()).code, 0);
    int frames = 0;
    for (const auto& e : fs::directory_iterator(d / "live")) {
      const std::string name = e.path().filename().string();
      const std::string a = slurp(e.path());
      EXPECT_EQ(a, slurp(d / "again" / name)) << look << " " << name;
      EXPECT_EQ(a, slurp(d2 / "live" / name)) << look << " " << name;
      ++frames;
    }
    EXPECT_EQ(frames, 21) << look;
    fs::remove_all(d);
    fs::remove_all(d2);
  }
}

// shoal new writes a commented template that validates; shoal scenes lists the shipped scenes.
TEST(Cli, NewAndScenes) {
  const fs::path d = temp_dir("new");
  fs::create_directories(d);
  const fs::path scene = d / "my_swarm.toml";
  Result r = shoal_cli("new " + scene.string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(slurp(scene).find("name = \"my_swarm\""), std::string::npos);
  EXPECT_NE(slurp(scene).find("# k1 = 1 "), std::string::npos);
  EXPECT_EQ(shoal_cli("validate " + scene.string()).code, 0);
  r = shoal_cli("new " + scene.string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("file exists"), std::string::npos);
  EXPECT_EQ(shoal_cli("new " + (d / "bad name").string()).code, 2);
  r = shoal_cli("scenes");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("thesis/forage_49.toml"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Thesis s6.3.1: 49 UAVs foraging, no predator"), std::string::npos) << r.out;
  fs::remove_all(d);
}
