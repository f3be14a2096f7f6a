// `shoal sweep` end to end: members equal the same runs made one by one (byte for byte), --jobs,
// a failing member, SIGINT then resume, refusals; and the same under mpirun -np 2 when shoal is
// built with MPI (skipped with a note otherwise).
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>
#include <vector>

#include "core/folder_lock.hpp"
#include "support.hpp"

namespace fs = std::filesystem;
using namespace shoal::test;

namespace {

const std::string kSource = SHOAL_SOURCE_DIR;

fs::path temp_dir(const std::string& name) { return fresh_temp_dir("shoal_sweep_", name); }

// A plan file in `dir` over the thesis's predator scene.
fs::path write_plan(const fs::path& dir, const std::string& name, const std::string& body) {
  fs::create_directories(dir);
  const fs::path p = dir / (name + ".toml");
  std::ofstream(p) << "[sweep]\nscene = \"" << kSource << "/scenes/thesis/predator_q1_49.toml\"\n" << body;
  return p;
}

// 2 speeds x 2 zipped food positions x 2 seeds = 8 members of 50 navigation steps.
const std::string kEight =
    "seeds = [1, 2]\n[set]\nscene.duration = 15.0\n[grid]\npredator.speed_factor = [1.2, 2.0]\n"
    "[zip]\nfood.x = [100.0, 118.0]\nfood.y = [90.0, 118.0]\n";

// runs.csv without its wall_s column (the only one that may differ between two sweeps).
std::string runs_without_wall(const fs::path& runs_csv) {
  std::istringstream in(slurp(runs_csv));
  std::string line, out;
  int wall = -1;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::string cur;
    std::istringstream fields(line);
    while (std::getline(fields, cur, ',')) f.push_back(cur);
    if (wall < 0)
      for (std::size_t i = 0; i < f.size(); ++i)
        if (f[i] == "wall_s") wall = static_cast<int>(i);
    for (std::size_t i = 0; i < f.size(); ++i)
      if (static_cast<int>(i) != wall) out += f[i] + ",";
    out += "\n";
  }
  return out;
}

// Every member of the sweep in `dir`, run again one by one with `shoal run` and the member's
// --set values from sweep.json, gives byte for byte the same agents.csv, metrics.csv, predator.csv.
void expect_members_equal_runs_one_by_one(const fs::path& dir, const fs::path& plan) {
  const auto j = nlohmann::json::parse(std::ifstream(dir / "sweep.json"));
  const fs::path one = dir.string() + "_one_by_one";
  fs::remove_all(one);
  int members = 0;
  for (const auto& m : j["members"]) {
    std::string args = "run " + j["scene"].get<std::string>() + " --quiet --no-plots --threads 1 --out " +
                       (one / m["folder"].get<std::string>()).string();
    for (const auto& s : m["set"]) args += " --set '" + s.get<std::string>() + "'";
    const Result r = shoal_cli(args);
    ASSERT_EQ(r.code, 0) << args << "\n" << r.out;
    for (const char* f : {"agents.csv", "metrics.csv", "predator.csv"}) {
      const fs::path a = dir / m["folder"].get<std::string>() / f, b = one / m["folder"].get<std::string>() / f;
      ASSERT_TRUE(fs::exists(a)) << a;
      EXPECT_TRUE(slurp(a) == slurp(b)) << a << " differs from the same run made alone";
    }
    ++members;
  }
  EXPECT_EQ(members, 8) << plan;
  fs::remove_all(one);
}

// Four members of 2000 navigation steps: long enough to be interrupted midway.
const std::string kLong =
    "seeds = [1, 2]\n[set]\nscene.duration = 1200.0\n[grid]\npredator.speed_factor = [1.2, 2.0]\n";

// After an interrupted sweep: at least one member stopped with a checkpoint, and every member
// folder either complete, interrupted (valid so far, with a checkpoint) or absent.
void expect_interrupted_sweep_consistent(const fs::path& d) {
  ASSERT_TRUE(fs::exists(d / "runs.csv"));
  const std::string runs = slurp(d / "runs.csv");
  EXPECT_NE(runs.find(",interrupted,"), std::string::npos) << runs;
  for (const char* m : {"member-0000", "member-0001", "member-0002", "member-0003"}) {
    if (!fs::exists(d / m)) continue;
    const auto j = nlohmann::json::parse(std::ifstream(d / m / "run.json"));
    if (j["status"] == "interrupted")
      EXPECT_TRUE(fs::exists(d / m / "checkpoint.bin")) << m;
    else
      EXPECT_EQ(j["status"], "complete") << m;
  }
}

}  // namespace

TEST(SweepCli, RefusedPlanIsOneLineExitCode2AndStartsNothing) {
  const fs::path d = temp_dir("refuse");
  const fs::path bad = write_plan(d, "bad", "seeds = [1]\n[grid]\npredator.speed_factor = [1.5, 0]\n");
  const Result r = shoal_cli("sweep " + bad.string() + " --out " + (d / "out").string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_EQ(r.out, "shoal: error: " + bad.string() + ":5: grid.predator.speed_factor[1]: must be in (0, 100], got 0\n");
  EXPECT_FALSE(fs::exists(d / "out"));
  EXPECT_EQ(shoal_cli("sweep " + (d / "missing.toml").string()).code, 2);
  // A folder that is not a sweep's, and a sweep folder of another plan, are refused.
  const fs::path good = write_plan(d, "good", "seeds = [1]\n[set]\nscene.duration = 1.5\n");
  fs::create_directories(d / "other");
  std::ofstream(d / "other" / "x.txt") << "x";
  Result o = shoal_cli("sweep " + good.string() + " --quiet --out " + (d / "other").string());
  EXPECT_EQ(o.code, 2) << o.out;
  EXPECT_NE(o.out.find("not a sweep folder"), std::string::npos) << o.out;
  ASSERT_EQ(shoal_cli("sweep " + good.string() + " --quiet --out " + (d / "s").string()).code, 0);
  const fs::path changed = write_plan(d, "good", "seeds = [1, 2]\n[set]\nscene.duration = 1.5\n");
  o = shoal_cli("sweep " + changed.string() + " --quiet --out " + (d / "s").string());
  EXPECT_EQ(o.code, 2) << o.out;
  EXPECT_NE(o.out.find("holds a sweep of other members"), std::string::npos) << o.out;
  fs::remove_all(d);
}

// The sweep folder's lock is the project's (core/folder_lock.hpp): a sweep leaves no lock file, a
// folder whose lock is held (by another sweep, or a run) is refused with one line, exit 1, and a
// link planted at the lock file's name is refused, not followed.
TEST(SweepCli, AFolderInUseOrALinkAtItsLockIsRefused) {
  const fs::path d = temp_dir("lock");
  const fs::path plan = write_plan(d, "one", "seeds = [1]\n[set]\nscene.duration = 1.5\n");
  const fs::path s = d / "s";
  const std::string sweep = "sweep " + plan.string() + " --quiet --out " + s.string();
  ASSERT_EQ(shoal_cli(sweep).code, 0);
  EXPECT_FALSE(fs::exists(fs::symlink_status(s / shoal::sim::kLockName)));
  {
    const shoal::sim::FolderLock held(s);
    const Result r = shoal_cli(sweep);
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_EQ(r.out, "shoal: error: " + s.string() + ": another shoal sweep is running in this folder\n");
  }
  fs::create_symlink(d / "elsewhere", s / shoal::sim::kLockName);
  const Result r = shoal_cli(sweep);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("cannot open the folder's lock file"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(fs::symlink_status(d / "elsewhere")));
  fs::remove(s / shoal::sim::kLockName);
  EXPECT_EQ(shoal_cli(sweep).code, 0);
  fs::remove_all(d);
}

TEST(SweepCli, MembersEqualTheSameRunsOneByOneForAnyJobs) {
  const fs::path d = temp_dir("eight");
  const fs::path plan = write_plan(d, "eight", kEight);
  const Result two = shoal_cli("sweep " + plan.string() + " --quiet --jobs 2 --out " + (d / "j2").string());
  ASSERT_EQ(two.code, 0) << two.out;
  const Result one = shoal_cli("sweep " + plan.string() + " --quiet --jobs 1 --threads 2 --out " + (d / "j1").string());
  ASSERT_EQ(one.code, 0) << one.out;
  EXPECT_EQ(runs_without_wall(d / "j1" / "runs.csv"), runs_without_wall(d / "j2" / "runs.csv"));
  EXPECT_EQ(slurp(d / "j1" / "summary.csv"), slurp(d / "j2" / "summary.csv"));
  const std::string runs = slurp(d / "j2" / "runs.csv");
  EXPECT_EQ(runs.substr(0, runs.find(",status")), "member,folder,predator.speed_factor,food.x,food.y,seed");
  EXPECT_NE(runs.find("\n5,member-0005,2,100,90,2,complete,0,"), std::string::npos) << runs;
  EXPECT_EQ(std::count(runs.begin(), runs.end(), '\n'), 9);
  const std::string summary = slurp(d / "j2" / "summary.csv");
  EXPECT_EQ(std::count(summary.begin(), summary.end(), '\n'), 5);  // header and 4 points
  expect_members_equal_runs_one_by_one(d / "j2", plan);
  // Run again: everything is complete, nothing runs, the tables are the same.
  const Result again = shoal_cli("sweep " + plan.string() + " --out " + (d / "j2").string());
  ASSERT_EQ(again.code, 0) << again.out;
  EXPECT_NE(again.out.find("8 complete already, 0 to resume, 0 to run"), std::string::npos) << again.out;
  EXPECT_EQ(slurp(d / "j2" / "runs.csv"), runs);
  fs::remove_all(d);
}

TEST(SweepCli, FailedMemberIsRecordedAndTheOthersGoOn) {
  const fs::path d = temp_dir("fail");
  fs::create_directories(d);
  const fs::path plan = d / "fail.toml";
  std::ofstream(plan) << "[sweep]\nscene = \"" << kSource << "/scenes/thesis/single_q1.toml\"\nseeds = [1]\n"
                      << "[set]\nscene.integrator = \"rk4\"\nscene.substeps = 1\noutput.every = 1\n"
                      << "[grid]\ncontrol.k1 = [1.0, 1e6, 2.0]\n";
  const Result r = shoal_cli("sweep " + plan.string() + " --quiet --out " + (d / "s").string());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("2 of 3 members complete"), std::string::npos) << r.out;
  const std::string runs = slurp(d / "s" / "runs.csv");
  EXPECT_NE(runs.find("\n0,member-0000,1,1,complete,0,"), std::string::npos) << runs;
  EXPECT_NE(runs.find("\n1,member-0001,1e+06,1,failed,1,"), std::string::npos) << runs;
  EXPECT_NE(runs.find("\n2,member-0002,2,1,complete,0,"), std::string::npos) << runs;
  EXPECT_NE(runs.find("control failed at t = "), std::string::npos) << runs;
  const auto j = nlohmann::json::parse(std::ifstream(d / "s" / "member-0001" / "run.json"));
  EXPECT_EQ(j["status"], "failed");
  fs::remove_all(d);
}

TEST(SweepCli, SigintThenResumeIsBitwiseTheUninterruptedSweep) {
  const fs::path d = temp_dir("sigint");
  const fs::path plan = write_plan(d, "long", kLong);
  ASSERT_EQ(shoal_cli("sweep " + plan.string() + " --quiet --jobs 2 --threads 1 --out " + (d / "ref").string()).code,
            0);
  const fs::path s = d / "int";
  const pid_t pid = spawn({SHOAL_BINARY, "sweep", plan.string(), "--jobs", "2", "--threads", "1", "--out", s.string()},
                          d / "int.log");
  ASSERT_TRUE(wait_for(pid, s / "member-0001" / "metrics.csv.partial")) << slurp(d / "int.log");
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  kill(pid, SIGINT);
  const int code = wait_exit_or_kill(pid, 300);
  const std::string log = slurp(d / "int.log");
  ASSERT_EQ(code, 130) << log;
  EXPECT_NE(log.find("shoal: sweep interrupted by SIGINT: "), std::string::npos) << log;
  EXPECT_NE(log.find("(continue with: shoal sweep " + plan.string() + " --out " + s.string() + ")"), std::string::npos)
      << log;
  expect_interrupted_sweep_consistent(s);
  const Result resumed = shoal_cli("sweep " + plan.string() + " --jobs 2 --threads 1 --out " + s.string());
  ASSERT_EQ(resumed.code, 0) << resumed.out;
  EXPECT_NE(resumed.out.find(" to resume"), std::string::npos) << resumed.out;
  EXPECT_EQ(runs_without_wall(s / "runs.csv"), runs_without_wall(d / "ref" / "runs.csv"));
  EXPECT_EQ(slurp(s / "summary.csv"), slurp(d / "ref" / "summary.csv"));
  for (const char* m : {"member-0000", "member-0001", "member-0002", "member-0003"})
    for (const char* f : {"agents.csv", "metrics.csv", "predator.csv"})
      EXPECT_TRUE(slurp(s / m / f) == slurp(d / "ref" / m / f)) << m << "/" << f;
  fs::remove_all(d);
}

// ---- under mpirun ---------------------------------------------------------------------------------

#ifdef SHOAL_HAVE_MPI
namespace {

std::vector<std::string> mpirun(int np) {
  return {SHOAL_MPIEXEC, "--oversubscribe", "--allow-run-as-root", "-np", std::to_string(np), SHOAL_BINARY};
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& a : v) s += (s.empty() ? "" : " ") + a;
  return s;
}

}  // namespace
#define SHOAL_NEEDS_MPI()
#else
#define SHOAL_NEEDS_MPI() GTEST_SKIP() << "shoal is built without MPI (install libopenmpi-dev and reconfigure): skipped"
#endif

TEST(SweepMpi, EightMembersOnTwoRanksEqualTheSameRunsOneByOne) {
  SHOAL_NEEDS_MPI();
#ifdef SHOAL_HAVE_MPI
  const fs::path d = temp_dir("mpi8");
  const fs::path plan = write_plan(d, "eight", kEight);
  const Result r = sh(joined(mpirun(2)) + " sweep " + plan.string() + " --out " + (d / "mpi").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("2 ranks x 1 job"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(" on rank 1 "), std::string::npos) << "rank 1 ran no member:\n" << r.out;
  ASSERT_EQ(shoal_cli("sweep " + plan.string() + " --quiet --out " + (d / "local").string()).code, 0);
  EXPECT_EQ(runs_without_wall(d / "mpi" / "runs.csv"), runs_without_wall(d / "local" / "runs.csv"));
  EXPECT_EQ(slurp(d / "mpi" / "summary.csv"), slurp(d / "local" / "summary.csv"));
  expect_members_equal_runs_one_by_one(d / "mpi", plan);
  fs::remove_all(d);
#endif
}

TEST(SweepMpi, SigintThenResumeOnTwoRanks) {
  SHOAL_NEEDS_MPI();
#ifdef SHOAL_HAVE_MPI
  const fs::path d = temp_dir("mpiint");
  const fs::path plan = write_plan(d, "long", kLong);
  ASSERT_EQ(shoal_cli("sweep " + plan.string() + " --quiet --jobs 2 --threads 1 --out " + (d / "ref").string()).code,
            0);
  const fs::path s = d / "int";
  std::vector<std::string> argv = mpirun(2);
  argv.insert(argv.end(), {"sweep", plan.string(), "--out", s.string()});
  const pid_t pid = spawn(argv, d / "int.log");
  ASSERT_TRUE(wait_for(pid, s / "member-0001" / "metrics.csv.partial")) << slurp(d / "int.log");
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  kill(pid, SIGINT);  // mpirun passes it on to the ranks as SIGTERM
  const int code = wait_exit_or_kill(pid, 120);
  ASSERT_NE(code, -9999) << "mpirun hung after SIGINT\n" << slurp(d / "int.log");
  EXPECT_NE(code, 0) << slurp(d / "int.log");
  // Whatever mpirun let rank 0 finish, every member folder is complete, interrupted with a
  // checkpoint, or absent; the same sweep again completes it bitwise.
  for (const char* m : {"member-0000", "member-0001", "member-0002", "member-0003"}) {
    if (!fs::exists(s / m / "run.json")) continue;
    const auto j = nlohmann::json::parse(std::ifstream(s / m / "run.json"));
    if (j["status"] != "complete") {
      EXPECT_TRUE(fs::exists(s / m / "checkpoint.bin")) << m;
    }
  }
  const Result resumed = sh(joined(mpirun(2)) + " sweep " + plan.string() + " --out " + s.string());
  ASSERT_EQ(resumed.code, 0) << resumed.out;
  EXPECT_EQ(runs_without_wall(s / "runs.csv"), runs_without_wall(d / "ref" / "runs.csv"));
  for (const char* m : {"member-0000", "member-0001", "member-0002", "member-0003"})
    for (const char* f : {"agents.csv", "metrics.csv", "predator.csv"})
      EXPECT_TRUE(slurp(s / m / f) == slurp(d / "ref" / m / f)) << m << "/" << f;
  fs::remove_all(d);
#endif
}

TEST(SweepMpi, AKilledRankEndsTheSweepWithAMessageNotAHang) {
  SHOAL_NEEDS_MPI();
#ifdef SHOAL_HAVE_MPI
  const fs::path d = temp_dir("mpikill");
  const fs::path plan = write_plan(d, "long", kLong);
  const fs::path s = d / "s";
  std::vector<std::string> argv = mpirun(2);
  argv.insert(argv.end(), {"sweep", plan.string(), "--out", s.string()});
  const pid_t pid = spawn(argv, d / "log");
  ASSERT_TRUE(wait_for(pid, s / "member-0001" / "metrics.csv.partial")) << slurp(d / "log");
  // Rank 1: the child of mpirun whose environment says so.
  pid_t rank1 = -1;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::istringstream stat(slurp(e.path() / "stat"));
    std::string f;
    std::vector<std::string> fields;
    while (stat >> f) fields.push_back(f);
    if (fields.size() < 4 || fields[3] != std::to_string(pid)) continue;
    const std::string env = slurp(e.path() / "environ");
    if (env.find(std::string("OMPI_COMM_WORLD_RANK=1") + '\0') != std::string::npos) rank1 = std::stoi(name);
  }
  ASSERT_GT(rank1, 0) << "rank 1 not found";
  kill(rank1, SIGKILL);
  const int code = wait_exit_or_kill(pid, 120);
  ASSERT_NE(code, -9999) << "mpirun hung after a rank died\n" << slurp(d / "log");
  EXPECT_NE(code, 0);
  const std::string log = slurp(d / "log");
  EXPECT_NE(log.find("rank 1"), std::string::npos) << log;
  // Rank 1's member got SIGTERM when its parent died: it stopped at a step boundary. Rank 0's
  // member is stopped by mpirun's teardown of the job: the sweep's forwarded SIGTERM, its parent's
  // death signal and, now and then, a third stop signal (rare: twice in more than 100 runs here; its
  // sender is not known) that aborts the orderly stop by design (docs/robustness.md). Each member
  // ends complete, interrupted with a checkpoint, or aborted by that third signal and recorded so.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  for (const char* m : {"member-0000", "member-0001"}) {
    if (!fs::exists(s / m / "run.json")) continue;
    const auto j = nlohmann::json::parse(std::ifstream(s / m / "run.json"));
    const std::string status = j.value("status", std::string());
    // On failure, what the member recorded and said, and what the sweep said.
    const std::string said = std::string(m) + " run.json: " + j.dump() + "\nmember log:\n" +
                             slurp(s / "logs" / (std::string(m) + ".log")) + "\nsweep log:\n" + slurp(d / "log");
    if (status == "interrupted") {
      EXPECT_TRUE(fs::exists(s / m / "checkpoint.bin")) << said;
    } else if (status == "aborted") {
      EXPECT_EQ(j.value("abort_reason", std::string()), "a third signal during the orderly stop") << said;
    } else {
      EXPECT_EQ(status, "complete") << said;
    }
  }
  fs::remove_all(d);
#endif
}

TEST(SweepMpi, RefusedPlanUnderMpirunIsOneLineFromRankZero) {
  SHOAL_NEEDS_MPI();
#ifdef SHOAL_HAVE_MPI
  const fs::path d = temp_dir("mpibad");
  const fs::path bad = write_plan(d, "bad", "seeds = [1]\n[zip]\nfood.x = [1, 2]\nfood.y = [1]\n");
  const Result r = sh(joined(mpirun(2)) + " sweep " + bad.string() + " --out " + (d / "out").string());
  EXPECT_EQ(r.code, 2) << r.out;
  const std::string line = "shoal: error: " + bad.string() +
                           ":6: zip.food.y: 1 values, but zip.food.x has 2 (zipped lists have equal lengths)\n";
  const std::size_t at = r.out.find(line);
  EXPECT_NE(at, std::string::npos) << r.out;
  EXPECT_EQ(r.out.find(line, at + 1), std::string::npos) << "printed by more than one rank:\n" << r.out;
  EXPECT_FALSE(fs::exists(d / "out"));
  fs::remove_all(d);
#endif
}
