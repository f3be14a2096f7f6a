// Runs under a hostile operator (issue 15): a second and third stop signal (class 3), two
// processes writing one folder (class 8), links planted at the temporary names (class 11).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "sim/output.hpp"
#include "sim/partial_path.hpp"

namespace fs = std::filesystem;

namespace {

const std::string kSource = SHOAL_SOURCE_DIR;
const std::string kPredator = kSource + "/scenes/thesis/predator_q1_49.toml";

fs::path temp_dir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("shoal_run_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

std::string slurp(const fs::path& f) {
  std::ifstream in(f, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

pid_t spawn(const std::vector<std::string>& args, const fs::path& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, 1);
    dup2(fd, 2);
    std::vector<char*> argv{const_cast<char*>(SHOAL_BINARY)};
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(SHOAL_BINARY, argv.data());
    _exit(127);
  }
  return pid;
}

int wait_exit(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// Waits until `f` exists (or the child ended); false if it ended first.
bool wait_for(pid_t pid, const fs::path& f) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (!fs::exists(f)) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) return false;
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

struct Result {
  int code;
  std::string out;
};

Result run_shoal(const std::vector<std::string>& args) {
  const fs::path log = fs::temp_directory_path() / ("shoal_run_log_" + std::to_string(::getpid()));
  const int code = wait_exit(spawn(args, log));
  Result r{code, slurp(log)};
  fs::remove(log);
  return r;
}

std::vector<std::string> long_run(const fs::path& out) {
  return {"run", kPredator, "--out", out.string(), "--no-plots", "--quiet", "--threads", "1",
          "--set", "scene.duration=600", "--checkpoint-every", "25"};
}

std::size_t lines(const std::string& s) { return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n')); }

}  // namespace

// Class 3: two stop signals in a row (GNU timeout, systemd) are one orderly stop: exit 128 + the
// first signal, run.json "interrupted", a checkpoint, nothing left under a .partial name, and the
// run resumes.
TEST(RobustRun, ASecondStopSignalIsAbsorbed) {
  for (const auto& [first, second, code, name] :
       {std::tuple{SIGTERM, SIGTERM, 143, "SIGTERM"}, std::tuple{SIGINT, SIGTERM, 130, "SIGINT"},
        std::tuple{SIGTERM, SIGINT, 143, "SIGTERM"}}) {
    const fs::path d = temp_dir("twice");
    const pid_t pid = spawn(long_run(d), d.string() + ".log");
    ASSERT_TRUE(wait_for(pid, d / "checkpoint.bin")) << slurp(d.string() + ".log");
    kill(pid, first);
    std::this_thread::sleep_for(std::chrono::microseconds(200));  // distinct deliveries
    kill(pid, second);
    const int got = wait_exit(pid);
    const auto j = nlohmann::json::parse(std::ifstream(d / "run.json"));
    EXPECT_EQ(j["status"], "interrupted");
    if (first == second) {
      EXPECT_EQ(got, code) << slurp(d.string() + ".log");
      EXPECT_EQ(j["signal"], name);
    } else {
      // Both pending at once (a loaded machine), the kernel delivers the lower number first: the
      // stop is the first one handled, the other is absorbed.
      EXPECT_EQ(got, j["signal"] == "SIGINT" ? 130 : 143) << slurp(d.string() + ".log");
    }
    EXPECT_TRUE(fs::exists(d / "checkpoint.bin"));
    for (const auto& e : fs::directory_iterator(d)) EXPECT_NE(e.path().extension(), ".partial") << e.path();
    const Result r = run_shoal({"resume", d.string(), "--no-plots", "--quiet", "--threads", "2"});
    EXPECT_EQ(r.code, 0) << r.out;
    fs::remove_all(d);
    fs::remove(d.string() + ".log");
  }
}

// Class 8: one process writes a folder. A second run (even with --force) or a second resume gets
// one line and exit 1, and the first goes on to valid outputs.
TEST(RobustRun, TwoProcessesCannotWriteOneFolder) {
  const fs::path d = temp_dir("lock");
  std::vector<std::string> args = long_run(d);
  args[9] = "scene.duration=3000";  // long enough for the two resumes below to overlap
  const pid_t a = spawn(args, d.string() + ".log");
  ASSERT_TRUE(wait_for(a, d / "metrics.csv.partial"));
  for (const std::vector<std::string>& second :
       {std::vector<std::string>{"run", kPredator, "--out", d.string(), "--no-plots", "--quiet", "--force"},
        std::vector<std::string>{"run", kPredator, "--out", d.string(), "--no-plots", "--quiet"},
        std::vector<std::string>{"resume", d.string(), "--no-plots", "--quiet"}}) {
    // (the resume needs a checkpoint to get as far as the lock)
    if (second[0] == "resume") {
      ASSERT_TRUE(wait_for(a, d / "checkpoint.bin"));
    }
    const Result r = run_shoal(second);
    EXPECT_EQ(r.code, 1) << second[0] << "\n" << r.out;
    EXPECT_EQ(lines(r.out), 1u) << r.out;
    EXPECT_EQ(r.out, "shoal: error: " + d.string() +
                         ": another shoal is writing this folder; wait for it to end or use another --out\n");
  }
  kill(a, SIGINT);
  ASSERT_EQ(wait_exit(a), 130) << slurp(d.string() + ".log");
  EXPECT_EQ(nlohmann::json::parse(std::ifstream(d / "run.json"))["status"], "interrupted");
  // Two resumes at once: the second is refused, the first completes. (The first runs on until
  // it is stopped: the second starts once the first holds the lock.)
  const pid_t r1 = spawn({"resume", d.string(), "--no-plots", "--quiet", "--threads", "1"}, d.string() + ".log1");
  ASSERT_TRUE(wait_for(r1, d / "metrics.csv.partial"));
  ASSERT_TRUE(wait_for(r1, d / ".shoal.lock"));
  const Result r2 = run_shoal({"resume", d.string(), "--no-plots", "--quiet"});
  kill(r1, SIGINT);
  const int c1 = wait_exit(r1);
  EXPECT_TRUE(c1 == 130 || c1 == 0) << slurp(d.string() + ".log1");
  if (r2.code != 0) {
    EXPECT_EQ(r2.code, 1) << r2.out;
    EXPECT_NE(r2.out.find("another shoal is writing this folder"), std::string::npos) << r2.out;
  } else {
    ADD_FAILURE() << "the second resume was not refused: " << r2.out;
  }
  EXPECT_EQ(run_shoal({"resume", d.string(), "--no-plots", "--quiet"}).code, 0);
  EXPECT_EQ(nlohmann::json::parse(std::ifstream(d / "run.json"))["status"], "complete");
  fs::remove_all(d);
  for (const char* s : {".log", ".log1"}) fs::remove(d.string() + s);
}

// Class 8: a failed rename says why (the cleanup after it overwrote the error: "Success").
TEST(RobustRun, AFailedRenameCarriesItsOwnErrno) {
  const fs::path d = temp_dir("errno");
  fs::create_directories(d / "final_is_a_folder" / "inside");
  std::ofstream(d / "final_is_a_folder.partial") << "x";
  shoal::sim::PartialPath p(d / "final_is_a_folder");
  try {
    p.commit();
    FAIL() << "renamed a file over a non-empty folder";
  } catch (const shoal::sim::OutputError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.find("Success"), std::string::npos) << m;
    EXPECT_NE(m.find("cannot rename into place: Is a directory"), std::string::npos) << m;
  }
  fs::remove_all(d);
}

// Class 11: a link planted at a temporary name is never followed (as root, a run used to write
// through it into the link's target): the link is replaced, the target untouched. And a resume
// does not open an output that is a link.
TEST(RobustRun, LinksPlantedAtTemporaryNamesAreNotFollowed) {
  for (const std::string& format : {std::string("csv"), std::string("hdf5")}) {
    const fs::path d = temp_dir("links_" + format), victim = d.string() + ".victim";
    std::ofstream(victim) << "precious\n";
    std::vector<std::string> args = long_run(d);
    args[9] = "scene.duration=6000";  // still running when it is stopped below
    args.insert(args.end(), {"--set", "output.format=" + format});
    const pid_t pid = spawn(args, d.string() + ".log");
    ASSERT_TRUE(wait_for(pid, d / "metrics.csv.partial"));
    // Written later: at each checkpoint and at the stop.
    for (const char* n : {"run.json.partial", "checkpoint.bin.partial"}) {
      std::error_code ec;
      for (int tries = 0; tries < 100; ++tries) {
        fs::create_symlink(victim, d / n, ec);
        if (!ec) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
      EXPECT_FALSE(ec) << n << ": " << ec.message();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // a periodic checkpoint or two
    kill(pid, SIGINT);
    EXPECT_EQ(wait_exit(pid), 130) << slurp(d.string() + ".log");
    EXPECT_EQ(slurp(victim), "precious\n") << format << ": the link's target was written";
    for (const auto& e : fs::directory_iterator(d))
      EXPECT_FALSE(fs::is_symlink(e.symlink_status())) << e.path() << " is still a link";
    EXPECT_EQ(nlohmann::json::parse(std::ifstream(d / "run.json"))["status"], "interrupted");
    // An output replaced by a link: the resume refuses to open it, and writes nothing through it.
    const fs::path traj = d / (format == "csv" ? "agents.csv" : "agents.h5");
    if (format == "csv") {
      fs::remove(traj);
      fs::create_symlink(victim, traj);
      const Result r = run_shoal({"resume", d.string(), "--no-plots", "--quiet"});
      EXPECT_NE(r.code, 0) << r.out;
      EXPECT_EQ(lines(r.out), 1u) << r.out;
      EXPECT_EQ(slurp(victim), "precious\n");
    }
    fs::remove_all(d);
    fs::remove(victim);
    fs::remove(d.string() + ".log");
  }
}

// Class 10: the up-front disk check counts every output: a 1e9-step run whose metrics.csv alone
// would need about 280 GiB is refused before it starts, naming each output's share.
TEST(RobustRun, DiskCheckCountsEveryOutput) {
  const fs::path d = temp_dir("disk");
  for (const std::vector<std::string>& sets :
       {std::vector<std::string>{"output.agents=false"}, std::vector<std::string>{"output.format=hdf5"}}) {
    std::vector<std::string> args = {"run", kPredator, "--out", d.string(), "--no-plots", "--quiet", "--force",
                                     "--set", "scene.duration=1e7", "--set", "scene.dt=0.01"};
    for (const std::string& s : sets) args.insert(args.end(), {"--set", s});
    const Result r = run_shoal(args);
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_EQ(lines(r.out), 1u) << r.out;
    EXPECT_EQ(r.out.rfind("shoal: error: " + d.string() + ": the outputs would need about ", 0), 0u) << r.out;
    EXPECT_NE(r.out.find("metrics.csv 286102 MiB"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("predator.csv "), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(d / "metrics.csv.partial"));
  }
  fs::remove_all(d);
}

namespace {

// Every entry of a folder: name, type, size and bytes (what "left exactly as found" compares).
std::map<std::string, std::string> snapshot(const fs::path& d) {
  std::map<std::string, std::string> m;
  for (const auto& e : fs::directory_iterator(d)) {
    const auto st = e.symlink_status();
    m[e.path().filename().string()] = std::to_string(static_cast<int>(st.type())) + ":" +
                                      (fs::is_regular_file(st) ? slurp(e.path()) : std::string());
  }
  return m;
}

}  // namespace

// Class 7: a resume that is refused (an output cut shorter than its checkpoint says, a missing
// one, both X and X.partial, an HDF5 file that is not one) exits 2 and leaves the folder exactly
// as it was found: nothing renamed, nothing cut.
TEST(RobustRun, ARefusedResumeLeavesTheFolderAsFound) {
  for (const std::string& format : {std::string("csv"), std::string("hdf5")}) {
    const fs::path d = temp_dir("refused_" + format);
    std::vector<std::string> args = long_run(d);
    args.insert(args.end(), {"--set", "output.format=" + format});
    const pid_t pid = spawn(args, d.string() + ".log");
    ASSERT_TRUE(wait_for(pid, d / "checkpoint.bin"));
    kill(pid, SIGINT);
    ASSERT_EQ(wait_exit(pid), 130) << slurp(d.string() + ".log");
    const std::string traj = format == "csv" ? "agents.csv" : "agents.h5";
    const std::vector<std::pair<std::string, std::function<void()>>> damage = {
        {"truncated", [&] { fs::resize_file(d / traj, format == "csv" ? 1000 : 200); }},
        {"metrics truncated", [&] { fs::resize_file(d / "metrics.csv", 10); }},
        {"missing", [&] { fs::rename(d / "predator.csv", d / "predator.csv.moved"); }},
        {"both", [&] { fs::copy_file(d / "metrics.csv", d / "metrics.csv.partial"); }},
    };
    const auto pristine = snapshot(d);
    for (const auto& [what, harm] : damage) {
      const fs::path saved = d.string() + ".saved";
      fs::remove_all(saved);
      fs::copy(d, saved, fs::copy_options::recursive);
      harm();
      const auto before = snapshot(d);
      const Result r = run_shoal({"resume", d.string(), "--no-plots", "--quiet"});
      EXPECT_EQ(r.code, 2) << format << " " << what << "\n" << r.out;
      EXPECT_EQ(lines(r.out), 1u) << r.out;
      EXPECT_NE(r.out.find("not resumed, the folder is left as it was"), std::string::npos) << r.out;
      EXPECT_TRUE(snapshot(d) == before) << format << " " << what << ": the refused resume changed the folder";
      fs::remove_all(d);
      fs::rename(saved, d);
    }
    EXPECT_TRUE(snapshot(d) == pristine);
    EXPECT_EQ(run_shoal({"resume", d.string(), "--no-plots", "--quiet"}).code, 0);
    fs::remove_all(d);
    fs::remove(d.string() + ".log");
  }
}
