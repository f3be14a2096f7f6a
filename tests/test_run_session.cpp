// The session around a run (run/session.hpp), in-process: a run through the session writes what
// `shoal run` writes; a second session on a folder in use is refused by the folder's lock; a stop
// and a resume through the session give the uninterrupted run's bytes; a resume whose folder does
// not match its checkpoint is refused with the folder as found; the hooks come in order.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/folder_lock.hpp"
#include "run/run.hpp"
#include "run/session.hpp"
#include "run/signals.hpp"
#include "support.hpp"

namespace fs = std::filesystem;
using namespace shoal;
using namespace shoal::test;

namespace {

const std::string kPredator = std::string(SHOAL_SOURCE_DIR) + "/scenes/thesis/predator_q1_49.toml";
const char* const kRows[] = {"agents.csv", "metrics.csv", "predator.csv"};

fs::path temp_dir(const std::string& name) { return fresh_temp_dir("shoal_session_", name); }

// `shoal run` of the thesis's predator scene cut to 60 navigation steps, one thread, no plots.
sim::SessionOptions short_run(const fs::path& out) {
  sim::SessionOptions o;
  o.scene_path = kPredator;
  o.sets = {"scene.duration=18.0"};
  o.out_dir = out.string();
  o.threads = 1;
  o.no_plots = true;
  o.quiet = true;
  o.command_line = "test_run_session";
  return o;
}

nlohmann::json record(const fs::path& dir) { return nlohmann::json::parse(std::ifstream(dir / "run.json")); }

// Every file of `dir` (name -> bytes): what "the folder as found" compares.
std::map<std::string, std::string> contents(const fs::path& dir) {
  std::map<std::string, std::string> m;
  for (const fs::directory_entry& e : fs::directory_iterator(dir)) m[e.path().filename().string()] = slurp(e.path());
  return m;
}

// An observer that asks the run to stop (as SIGINT would) once it has seen navigation step `at`.
class StopAt final : public sim::RunObserver {
 public:
  explicit StopAt(std::int64_t at) : at_(at) {}
  bool wants_frames() const override { return true; }
  void on_frame(const sim::FrameView& f) override {
    if (f.step >= at_) sim::request_stop(SIGINT);
  }
  std::vector<sim::OutputFile> finish(sim::RunStatus) override { return {}; }

 private:
  std::int64_t at_;
};

}  // namespace

TEST(RunSession, ARunThroughTheSessionWritesWhatTheCommandWrites) {
  const fs::path d = temp_dir("run");
  testing::internal::CaptureStdout();
  const int code = sim::run_session(short_run(d / "session"));
  const std::string out = testing::internal::GetCapturedStdout();
  ASSERT_EQ(code, 0) << out;
  EXPECT_NE(out.find("predator_q1_49: 49 agents, 60 steps (18.0 s simulated)"), std::string::npos) << out;
  EXPECT_NE(out.find("outputs: " + (d / "session").string() + "\n"), std::string::npos) << out;
  EXPECT_EQ(record(d / "session")["status"], "complete");
  EXPECT_EQ(record(d / "session")["command_line"], "test_run_session");
  EXPECT_FALSE(fs::exists(d / "session" / sim::kLockName));  // the lock goes with the session
  const Result cli = shoal_cli("run " + kPredator + " --set scene.duration=18.0 --threads 1 --no-plots --quiet --out " +
                               (d / "cli").string());
  ASSERT_EQ(cli.code, 0) << cli.out;
  for (const char* f : kRows) EXPECT_TRUE(slurp(d / "session" / f) == slurp(d / "cli" / f)) << f;
  fs::remove_all(d);
}

TEST(RunSession, ASecondSessionOnTheSameFolderIsRefusedByTheLock) {
  const fs::path d = temp_dir("lock");
  const sim::SessionOptions first = short_run(d);
  int second_code = -1;
  std::string second_err;
  std::map<std::string, std::string> before, after;
  sim::SessionHooks hooks;
  // The observers are made once the first session holds the folder: the second one starts then.
  hooks.observers = [&](const sim::Scene&, const sim::ObserverRequest& r) {
    EXPECT_EQ(r.out_dir, d);
    before = contents(d);
    sim::SessionOptions second = short_run(d);
    second.force = true;  // it would replace the first's outputs if the lock let it in
    testing::internal::CaptureStderr();
    second_code = sim::run_session(second);
    second_err = testing::internal::GetCapturedStderr();
    after = contents(d);
    return std::vector<std::unique_ptr<sim::RunObserver>>{};
  };
  testing::internal::CaptureStdout();
  const int first_code = sim::run_session(first, hooks);
  testing::internal::GetCapturedStdout();
  EXPECT_EQ(second_code, 1);
  EXPECT_EQ(second_err, "shoal: error: " + d.string() +
                            ": another shoal is writing this folder; wait for it to end or use another "
                            "--out\n");
  EXPECT_EQ(before, after);
  ASSERT_EQ(first_code, 0);
  EXPECT_EQ(record(d)["status"], "complete");
  fs::remove_all(d);
}

TEST(RunSession, AStopAndAResumeThroughTheSessionGiveTheUninterruptedRun) {
  const fs::path d = temp_dir("resume");
  testing::internal::CaptureStdout();
  ASSERT_EQ(sim::run_session(short_run(d / "whole")), 0);
  testing::internal::GetCapturedStdout();

  sim::SessionHooks stop;
  stop.observers = [](const sim::Scene&, const sim::ObserverRequest&) {
    std::vector<std::unique_ptr<sim::RunObserver>> v;
    v.push_back(std::make_unique<StopAt>(25));
    return v;
  };
  testing::internal::CaptureStderr();
  const int stopped = sim::run_session(short_run(d / "parts"), stop);
  const std::string err = testing::internal::GetCapturedStderr();
  sim::request_stop(0);
  ASSERT_EQ(stopped, 130) << err;
  const fs::path parts = d / "parts";
  EXPECT_EQ(err, "shoal: interrupted by SIGINT after navigation step 25 of 60; outputs are valid so far and " +
                     (parts / "checkpoint.bin").string() + " holds a checkpoint (continue with: shoal resume " +
                     parts.string() + ")\n");
  EXPECT_EQ(record(parts)["status"], "interrupted");
  const std::string id = record(parts)["run_id"];
  ASSERT_TRUE(fs::exists(parts / "checkpoint.bin"));

  // A copy whose metrics.csv was changed since the checkpoint: refused, exit 2, the folder as found.
  const fs::path changed = d / "changed";
  fs::copy(parts, changed);
  {
    std::fstream f(changed / "metrics.csv", std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(200);
    f.put('#');
  }
  const std::map<std::string, std::string> found = contents(changed);
  sim::SessionOptions refused = short_run({});
  refused.scene_path.clear();
  refused.sets.clear();
  refused.out_dir.clear();
  refused.resume_dir = changed.string();
  testing::internal::CaptureStderr();
  EXPECT_EQ(sim::run_session(refused), 2);
  const std::string why = testing::internal::GetCapturedStderr();
  EXPECT_NE(why.find("differ from what the checkpoint recorded"), std::string::npos) << why;
  EXPECT_NE(why.find("; not resumed, the folder is left as it was\n"), std::string::npos) << why;
  EXPECT_EQ(contents(changed), found);

  sim::SessionOptions resume = refused;
  resume.resume_dir = parts.string();
  resume.command_line = "test_run_session resume";
  testing::internal::CaptureStdout();
  const int resumed = sim::run_session(resume);
  const std::string out = testing::internal::GetCapturedStdout();
  ASSERT_EQ(resumed, 0) << out;
  EXPECT_NE(out.find("outputs: " + parts.string() + "\n"), std::string::npos) << out;
  const nlohmann::json j = record(parts);
  EXPECT_EQ(j["status"], "complete");
  EXPECT_EQ(j["resumed_from_step"], 25);
  EXPECT_EQ(j["resume_command_line"], "test_run_session resume");
  EXPECT_EQ(j["run_id"], id);  // a resume keeps the run's id
  EXPECT_FALSE(fs::exists(parts / "checkpoint.bin"));
  for (const char* f : kRows) EXPECT_TRUE(slurp(parts / f) == slurp(d / "whole" / f)) << f;
  fs::remove_all(d);
}

TEST(RunSession, TheHooksComeInOrderAndCanEndTheSession) {
  const fs::path d = temp_dir("hooks");
  // The backend's check sees the loaded scene before the folder exists; its code ends the session.
  sim::SessionHooks end;
  std::string seen;
  end.before_folder = [&](const sim::Scene& s) {
    seen = s.params.scene.name;
    EXPECT_FALSE(fs::exists(d));
    return 7;
  };
  EXPECT_EQ(sim::run_session(short_run(d), end), 7);
  EXPECT_EQ(seen, "predator_q1_49");
  EXPECT_FALSE(fs::exists(d));
  // Without an observer factory (a build without the renderer) plots are refused, the folder untouched.
  sim::SessionOptions plots = short_run(d);
  plots.no_plots = false;
  testing::internal::CaptureStderr();
  EXPECT_EQ(sim::run_session(plots), 1);
  EXPECT_EQ(testing::internal::GetCapturedStderr(),
            "shoal: error: --video/--frames/plots: this build has no renderer (use --no-plots)\n");
  EXPECT_FALSE(fs::exists(d));
  // A refused scene is exit 2 with one line, before any hook.
  sim::SessionOptions bad = short_run(d);
  bad.sets.push_back("scene.dt=0");
  bool called = false;
  sim::SessionHooks any;
  any.before_folder = [&](const sim::Scene&) {
    called = true;
    return -1;
  };
  testing::internal::CaptureStderr();
  EXPECT_EQ(sim::run_session(bad, any), 2);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(err.rfind("shoal: error: ", 0), 0u) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_FALSE(called);
  EXPECT_FALSE(fs::exists(d));
}
