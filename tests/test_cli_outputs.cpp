// Outputs that can be trusted: run.json lists every file the run wrote (name, bytes, SHA-256),
// and --force over a folder of another run removes what that run's record lists, and nothing else.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "run/run_folder.hpp"
#include "support.hpp"

namespace fs = std::filesystem;
using namespace shoal;
using test::Result;
using test::shoal_cli;

namespace {

std::string scene(const char* rel) { return std::string(SHOAL_SOURCE_DIR) + "/scenes/" + rel; }

nlohmann::json record(const fs::path& d) {
  std::ifstream in(d / "run.json");
  return nlohmann::json::parse(in);
}

std::set<std::string> listed(const nlohmann::json& j) {
  std::set<std::string> names;
  for (const auto& f : j["files"]) names.insert(f["name"].get<std::string>());
  return names;
}

std::set<std::string> present(const fs::path& d) {
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(d)) names.insert(e.path().filename().string());
  return names;
}

}  // namespace

TEST(Outputs, RunJsonListsEveryFileWithItsHash) {
  const fs::path d = fs::temp_directory_path() / ("shoal_outputs_list_" + std::to_string(::getpid()));
  fs::remove_all(d);
  const Result r =
      shoal_cli("run " + scene("thesis/two_uav.toml") + " --quiet --out " + d.string() + " --set scene.duration=6");
  ASSERT_EQ(r.code, 0) << r.out;
  const nlohmann::json j = record(d);
  std::set<std::string> want = present(d);
  want.erase("run.json");
  EXPECT_EQ(listed(j), want);
  EXPECT_TRUE(want.count("predator.csv") && want.count("plot_metrics.png")) << r.out;
  for (const auto& f : j["files"]) {
    const fs::path p = d / f["name"].get<std::string>();
    EXPECT_EQ(f["bytes"].get<std::uint64_t>(), fs::file_size(p)) << p;
    EXPECT_EQ(f["sha256"].get<std::string>(), sim::file_sha256(p)) << p;
  }
  EXPECT_EQ(j["backend"], "cpu");
  EXPECT_TRUE(j["timing"].contains("simulation"));
  EXPECT_TRUE(j["summary"].contains("min_pair_dist"));
  fs::remove_all(d);
}

TEST(Outputs, ForceRemovesWhatThePreviousRecordListsAndNothingElse) {
  const fs::path d = fs::temp_directory_path() / ("shoal_outputs_force_" + std::to_string(::getpid()));
  fs::remove_all(d);
  // A predator scene with a video, its plots and a predator.csv.
  Result r =
      shoal_cli("run " + scene("thesis/two_uav.toml") + " --quiet --out " + d.string() + " --video " +
                (d / "video.mp4").string() + " --set scene.duration=3 --set video.width=320 --set video.height=240");
  ASSERT_EQ(r.code, 0) << r.out;
  ASSERT_TRUE(fs::exists(d / "video.mp4") && fs::exists(d / "predator.csv") && fs::exists(d / "plot_snapshots.png"));
  { std::ofstream(d / "my_notes.txt") << "keep me\n"; }
  // Without --force the folder is refused, untouched.
  r = shoal_cli("run " + scene("thesis/forage_49.toml") + " --quiet --no-plots --out " + d.string() +
                " --set scene.duration=3");
  EXPECT_EQ(r.code, 1);
  EXPECT_TRUE(fs::exists(d / "video.mp4"));
  // Another scene (no predator, no video, no plots) with --force.
  r = shoal_cli("run " + scene("thesis/forage_49.toml") + " --quiet --no-plots --force --out " + d.string() +
                " --set scene.duration=3");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("--force: left 1 file(s) no shoal run recorded here: my_notes.txt"), std::string::npos) << r.out;
  const std::set<std::string> now = present(d);
  EXPECT_EQ(now, (std::set<std::string>{"agents.csv", "metrics.csv", "run.json", "my_notes.txt"}));
  std::set<std::string> want = now;
  want.erase("run.json");
  want.erase("my_notes.txt");
  EXPECT_EQ(listed(record(d)), want);
  fs::remove_all(d);
}

TEST(Outputs, SetTakesOneValueSeedIsAShortcutAndHelpWorks) {
  const fs::path d = fs::temp_directory_path() / ("shoal_outputs_set_" + std::to_string(::getpid()));
  fs::remove_all(d);
  // --set before the scene: the scene path is not swallowed as a second value.
  Result r = shoal_cli("run --set scene.duration=3 --seed 7 " + scene("thesis/two_uav.toml") +
                       " --quiet --no-plots --out " + d.string());
  ASSERT_EQ(r.code, 0) << r.out;
  const nlohmann::json j = record(d);
  EXPECT_EQ(j["seed"], 7);
  EXPECT_EQ(j["steps"], 10);
  // metrics.csv starts at t = 0, like agents.csv: 10 steps, 11 rows and the header.
  std::ifstream m(d / "metrics.csv");
  std::string line;
  int rows = -1;
  while (std::getline(m, line)) ++rows;
  EXPECT_EQ(rows, 11);
  r = shoal_cli("help");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("Subcommands:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("resume"), std::string::npos) << r.out;
  r = shoal_cli("validate " + scene("thesis/single_q1.toml"));
  EXPECT_NE(r.out.find("ok (1 agent, "), std::string::npos) << r.out;
  fs::remove_all(d);
}
