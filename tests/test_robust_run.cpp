// Runs under a hostile operator (docs/robustness.md): a second and third stop signal, two
// processes writing one folder, links planted at the temporary names. Over 600 lines on purpose:
// one binary per ctest group, its cases sharing the child-process and folder helpers at the top.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <hdf5.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "core/output.hpp"
#include "core/partial_path.hpp"
#include "support.hpp"

namespace fs = std::filesystem;
using namespace shoal::test;

namespace {

const std::string kSource = SHOAL_SOURCE_DIR;
const std::string kPredator = kSource + "/scenes/thesis/predator_q1_49.toml";

fs::path temp_dir(const std::string& name) { return fresh_temp_dir("shoal_run_", name); }

Result run_shoal(const std::vector<std::string>& args) {
  const fs::path log = fs::temp_directory_path() / ("shoal_run_log_" + std::to_string(::getpid()));
  const int code = wait_exit(spawn_shoal(args, log));
  Result r{code, slurp(log)};
  fs::remove(log);
  return r;
}

std::vector<std::string> long_run(const fs::path& out) {
  return {"run",       kPredator, "--out", out.string(),         "--no-plots",         "--quiet",
          "--threads", "1",       "--set", "scene.duration=600", "--checkpoint-every", "25"};
}

}  // namespace

// Class 3: two stop signals in a row (GNU timeout, systemd) are one orderly stop: exit 128 + the
// first signal, run.json "interrupted", a checkpoint, nothing left under a .partial name, and the
// run resumes.
TEST(RobustRun, ASecondStopSignalIsAbsorbed) {
  for (const auto& [first, second, code, name] :
       {std::tuple{SIGTERM, SIGTERM, 143, "SIGTERM"}, std::tuple{SIGINT, SIGTERM, 130, "SIGINT"},
        std::tuple{SIGTERM, SIGINT, 143, "SIGTERM"}}) {
    const fs::path d = temp_dir("twice");
    const pid_t pid = spawn_shoal(long_run(d), d.string() + ".log");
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
  const pid_t a = spawn_shoal(args, d.string() + ".log");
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
  const pid_t r1 = spawn_shoal({"resume", d.string(), "--no-plots", "--quiet", "--threads", "1"}, d.string() + ".log1");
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
    const pid_t pid = spawn_shoal(args, d.string() + ".log");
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
    std::vector<std::string> args = {"run",          kPredator, "--out", d.string(),           "--no-plots",
                                     "--quiet",      "--force", "--set", "scene.duration=1e7", "--set",
                                     "scene.dt=0.01"};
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
    m[e.path().filename().string()] =
        std::to_string(static_cast<int>(st.type())) + ":" + (fs::is_regular_file(st) ? slurp(e.path()) : std::string());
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
    const pid_t pid = spawn_shoal(args, d.string() + ".log");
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

namespace {

// Runs `args` until `until` exists, then sends `sig` (after `extra` more time); returns the exit.
int run_until(const std::vector<std::string>& args, const fs::path& until, int sig, const fs::path& log,
              std::chrono::microseconds extra = std::chrono::microseconds(0)) {
  const pid_t pid = spawn_shoal(args, log);
  if (!wait_for(pid, until)) return wait_exit(pid) == 0 ? -1 : -2;  // ended (or failed) first
  std::this_thread::sleep_for(extra);
  kill(pid, sig);
  return wait_exit(pid);
}

// Every dataset of agents.h5 as bytes (t, step, the per-agent columns), and its first extent.
std::map<std::string, std::string> h5_datasets(const fs::path& f, hsize_t* frames = nullptr) {
  std::map<std::string, std::string> m;
  const hid_t file = H5Fopen(f.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file < 0) return m;
  for (const char* name :
       {"t", "step", "x", "y", "theta", "u1", "u2", "xd", "yd", "thetad", "vd", "wd", "zx", "zy", "ztheta", "mode"}) {
    const hid_t d = H5Dopen2(file, name, H5P_DEFAULT);
    if (d < 0) continue;
    const hid_t space = H5Dget_space(d), type = H5Dget_type(d);
    hsize_t dims[2] = {1, 1};
    H5Sget_simple_extent_dims(space, dims, nullptr);
    if (frames) *frames = dims[0];
    std::string bytes(dims[0] * dims[1] * H5Tget_size(type), '\0');
    if (!bytes.empty()) H5Dread(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data());
    m[name] = bytes;
    H5Tclose(type);
    H5Sclose(space);
    H5Dclose(d);
  }
  H5Fclose(file);
  return m;
}

std::string json_string(const fs::path& f, const char* key) {
  std::ifstream in(f);
  const auto j = nlohmann::json::parse(in, nullptr, false);
  return j.is_object() && j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : std::string();
}

}  // namespace

// Class 1: a checkpoint is bound to its folder's outputs. Run B's checkpoint copied into run A's
// folder is refused (exit 2, one line naming the file and what differs, the folder byte for byte
// as found): by run.json's run id, and without run.json (a hard kill before any record) by the
// outputs' SHA-256 (agents.csv) or agents.h5's run id. Variant: one byte of agents.csv changed
// below the checkpoint's length. The untouched folder then resumes.
TEST(RobustRun, ACheckpointOfAnotherRunIsRefused) {
  for (const std::string& format : {std::string("csv"), std::string("hdf5")}) {
    const fs::path a = temp_dir("bind_a_" + format), b = temp_dir("bind_b_" + format);
    std::vector<std::string> args_a = long_run(a), args_b = long_run(b);
    args_a.insert(args_a.end(), {"--set", "output.format=" + format});
    args_b.insert(args_b.end(), {"--set", "output.format=" + format, "--seed", "2"});  // same width, other rows
    ASSERT_EQ(run_until(args_a, a / "checkpoint.bin", SIGINT, a.string() + ".log"), 130) << slurp(a.string() + ".log");
    ASSERT_EQ(run_until(args_b, b / "checkpoint.bin", SIGINT, b.string() + ".log"), 130) << slurp(b.string() + ".log");
    const std::string id_a = json_string(a / "run.json", "run_id"), id_b = json_string(b / "run.json", "run_id");
    EXPECT_EQ(id_a.size(), 32u);
    EXPECT_NE(id_a, id_b);
    const fs::path saved = a.string() + ".saved";
    fs::remove_all(saved);
    fs::copy(a, saved, fs::copy_options::recursive);
    const std::string traj = format == "csv" ? "agents.csv" : "agents.h5";
    const std::vector<std::tuple<std::string, std::function<void()>, std::string>> harms = {
        {"B's checkpoint",
         [&] { fs::copy_file(b / "checkpoint.bin", a / "checkpoint.bin", fs::copy_options::overwrite_existing); },
         "run.json: records run " + id_a + ", checkpoint.bin belongs to run " + id_b},
        {"B's checkpoint, no run.json",
         [&] {
           fs::copy_file(b / "checkpoint.bin", a / "checkpoint.bin", fs::copy_options::overwrite_existing);
           fs::remove(a / "run.json");
         },
         // (B's agents.csv is longer or shorter: the length or the SHA-256 differs)
         format == "csv" ? "agents.csv: " : traj + ": cannot resume: it belongs to run " + id_a},
        {"a value of the trajectory changed",
         [&] {
           if (format == "csv") {
             std::fstream f(a / traj, std::ios::in | std::ios::out | std::ios::binary);
             f.seekp(5000);
             f.put(slurp(a / traj)[5000] == '1' ? '2' : '1');
             return;
           }
           // agents.h5: x of agent 3 in frame 1, through the library (a byte offset may be padding)
           const hid_t file = H5Fopen((a / traj).c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
           const hid_t x = H5Dopen2(file, "x", H5P_DEFAULT), space = H5Dget_space(x);
           const hsize_t start[2] = {1, 3}, one[2] = {1, 1};
           H5Sselect_hyperslab(space, H5S_SELECT_SET, start, nullptr, one, nullptr);
           const hid_t mem = H5Screate_simple(2, one, nullptr);
           const double v = 1234.5;
           EXPECT_GE(H5Dwrite(x, H5T_NATIVE_DOUBLE, mem, space, H5P_DEFAULT, &v), 0);
           H5Sclose(mem);
           H5Sclose(space);
           H5Dclose(x);
           H5Fclose(file);
         },
         format == "csv" ? "agents.csv: its first " : "agents.h5: cannot resume: its first "},
        {"a byte of metrics.csv changed",
         [&] {
           std::fstream f(a / "metrics.csv", std::ios::in | std::ios::out | std::ios::binary);
           f.seekp(300);
           f.put('7' == slurp(a / "metrics.csv")[300] ? '8' : '7');
         },
         "metrics.csv: its first "},
    };
    for (const auto& [what, harm, says] : harms) {
      harm();
      const auto before = snapshot(a);
      const Result r = run_shoal({"resume", a.string(), "--no-plots", "--quiet"});
      EXPECT_EQ(r.code, 2) << format << ", " << what << ": " << r.out;
      EXPECT_EQ(lines(r.out), 1u) << r.out;
      EXPECT_NE(r.out.find(says), std::string::npos) << format << ", " << what << ": " << r.out;
      EXPECT_NE(r.out.find("not resumed, the folder is left as it was"), std::string::npos) << r.out;
      EXPECT_TRUE(snapshot(a) == before) << format << ", " << what << ": the refused resume changed the folder";
      fs::remove_all(a);
      fs::copy(saved, a, fs::copy_options::recursive);
    }
    const Result ok = run_shoal({"resume", a.string(), "--no-plots", "--quiet"});
    EXPECT_EQ(ok.code, 0) << ok.out;
    EXPECT_EQ(json_string(a / "run.json", "run_id"), id_a) << "a resume keeps the run id";
    for (const fs::path& p : {a, b, saved}) {
      fs::remove_all(p);
      fs::remove(p.string() + ".log");
    }
  }
}

// Class 1, the --force case: a hard-killed run leaves a stale checkpoint; `run --force` of a scene
// of another width over it removes it, so a resume is refused ("no checkpoint") before the new
// run's first checkpoint and, after it, continues the new run to exactly its uninterrupted
// outputs; never a "complete" with rows of the old width.
TEST(RobustRun, ForceOverAHardKilledRunNeverResumesTheOldCheckpoint) {
  const fs::path d = temp_dir("force_kill"), ref = temp_dir("force_ref");
  const std::string two = kSource + "/scenes/thesis/two_uav.toml";
  auto inode = [](const fs::path& f) {
    struct stat st {};
    return ::stat(f.c_str(), &st) == 0 ? static_cast<long long>(st.st_ino) : -1LL;
  };
  std::vector<std::string> ref_args = {"run",     two,         "--out", ref.string(), "--no-plots",
                                       "--quiet", "--threads", "1",     "--set",      "scene.duration=30000"};
  ASSERT_EQ(run_shoal(ref_args).code, 0);
  for (int trial = 0; trial < 2; ++trial) {
    fs::remove_all(d);  // each trial starts from its own hard-killed run, not the last trial's folder
    ASSERT_EQ(run_until(long_run(d), d / "checkpoint.bin", SIGKILL, d.string() + ".log"), 128 + SIGKILL)
        << slurp(d.string() + ".log");
    const long long stale = inode(d / "checkpoint.bin");
    ASSERT_GE(stale, 0);
    // trial 0: no periodic checkpoint, killed once --force removed the stale one; trial 1: killed
    // after the new run wrote its own.
    std::vector<std::string> args = ref_args;
    args[3] = d.string();
    args.insert(args.end(), {"--force", "--checkpoint-every", trial == 0 ? "1000000000" : "50"});
    const pid_t pid = spawn_shoal(args, d.string() + ".log");
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    for (;;) {
      const long long now = inode(d / "checkpoint.bin");
      if (trial == 0 ? now < 0 : (now >= 0 && now != stale)) break;
      ASSERT_LT(std::chrono::steady_clock::now(), deadline) << slurp(d.string() + ".log");
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    kill(pid, SIGKILL);
    ASSERT_EQ(wait_exit(pid), 128 + SIGKILL) << "the new run ended before it was killed";
    const Result r = run_shoal({"resume", d.string(), "--no-plots", "--quiet", "--threads", "2"});
    if (trial == 0) {
      EXPECT_EQ(r.code, 2) << r.out;
      EXPECT_NE(r.out.find("checkpoint.bin: no checkpoint"), std::string::npos) << r.out;
    } else {
      ASSERT_EQ(r.code, 0) << r.out;
      for (const char* f : {"agents.csv", "metrics.csv", "predator.csv"})
        EXPECT_TRUE(slurp(d / f) == slurp(ref / f)) << f << " is not the new run's";
      EXPECT_EQ(nlohmann::json::parse(std::ifstream(d / "run.json"))["agents"], 2);
    }
  }
  for (const fs::path& p : {d, ref}) {
    fs::remove_all(p);
    fs::remove(p.string() + ".log");
  }
}

// Class 2: agents.h5 after SIGKILL. Killed at different moments (mid-row, mid-checkpoint), each
// resume either completes to exactly the uninterrupted run's datasets or is refused with exit 2
// and one line; never a crash, never "complete" with other data. Compressed and not.
TEST(RobustRun, Hdf5HardKillsResumeToTheUninterruptedRun) {
  for (const std::string& deflate : {std::string("0"), std::string("1")}) {
    const fs::path ref = temp_dir("h5kill_ref" + deflate);
    std::vector<std::string> args = long_run(ref);
    args[9] = "scene.duration=1200";
    args.insert(args.end(), {"--set", "output.format=hdf5", "--set", "output.deflate=" + deflate, "--set",
                             "output.every=10"});  // many chunk rows: the index grows while it is killed
    std::vector<std::string> whole = args;
    whole.erase(whole.begin() + 10, whole.begin() + 12);  // no --checkpoint-every
    ASSERT_EQ(run_shoal(whole).code, 0);
    const auto expected = h5_datasets(ref / "agents.h5");
    ASSERT_EQ(expected.size(), 16u);
    int completed = 0;
    for (int trial = 0; trial < 5; ++trial) {
      const fs::path d = temp_dir("h5kill" + deflate + "_" + std::to_string(trial));
      std::vector<std::string> a = args;
      a[3] = d.string();
      a[11] = "3";  // a checkpoint every 3 steps: kills land during them too
      const int killed =
          run_until(a, d / "checkpoint.bin", SIGKILL, d.string() + ".log", std::chrono::microseconds(trial * 37000));
      ASSERT_EQ(killed, 128 + SIGKILL) << slurp(d.string() + ".log");
      const Result r = run_shoal({"resume", d.string(), "--no-plots", "--quiet", "--threads", "2"});
      EXPECT_LT(r.code, 128) << "resume crashed: " << r.out;
      if (r.code == 0) {
        ++completed;
        EXPECT_TRUE(h5_datasets(d / "agents.h5") == expected) << "deflate " << deflate << ", trial " << trial;
        EXPECT_FALSE(fs::exists(d / "agents.h5.rebuild.partial"));
      } else {
        EXPECT_EQ(r.code, 2) << r.out;
        EXPECT_EQ(lines(r.out), 1u) << r.out;
      }
      fs::remove_all(d);
      fs::remove(d.string() + ".log");
    }
    EXPECT_GE(completed, 3) << "deflate " << deflate << ": most hard kills should resume";
    fs::remove_all(ref);
  }
}

// Class 2: agents.h5 with deliberately damaged metadata (the superblock, the object headers, the
// chunk index) is refused with exit 2 and one line, never a crash, and the folder is left as found.
TEST(RobustRun, Hdf5WithDamagedMetadataIsRefused) {
  const fs::path d = temp_dir("h5damage");
  std::vector<std::string> args = long_run(d);
  args.insert(args.end(), {"--set", "output.format=hdf5"});
  ASSERT_EQ(run_until(args, d / "checkpoint.bin", SIGKILL, d.string() + ".log", std::chrono::milliseconds(100)),
            128 + SIGKILL);
  const fs::path h5 = d / "agents.h5.partial";
  ASSERT_TRUE(fs::exists(h5));
  const fs::path saved = d.string() + ".saved";
  fs::remove_all(saved);
  fs::copy(d, saved, fs::copy_options::recursive);
  int refused = 0;
  for (const std::streamoff at : {0, 100, 800, 1200, 2000, 3000, 5000}) {
    {
      std::fstream f(h5, std::ios::in | std::ios::out | std::ios::binary);
      f.seekp(at);
      const std::string junk(64, '\xff');
      f.write(junk.data(), static_cast<std::streamsize>(junk.size()));
    }
    const auto before = snapshot(d);
    const Result r = run_shoal({"resume", d.string(), "--no-plots", "--quiet"});
    EXPECT_LT(r.code, 128) << "offset " << at << ": crashed: " << r.out;
    if (r.code != 0) {
      ++refused;
      EXPECT_EQ(r.code, 2) << "offset " << at << ": " << r.out;
      EXPECT_EQ(lines(r.out), 1u) << r.out;
      EXPECT_NE(r.out.find("agents.h5.partial: cannot resume: "), std::string::npos) << r.out;
      EXPECT_TRUE(snapshot(d) == before) << "offset " << at << ": the refused resume changed the folder";
    }
    fs::remove_all(d);
    fs::copy(saved, d, fs::copy_options::recursive);
  }
  EXPECT_GE(refused, 5);
  fs::remove_all(d);
  fs::remove_all(saved);
  fs::remove(d.string() + ".log");
}

namespace {

// Starts shoal in a session (and process group) of its own, as a service manager does.
pid_t spawn_session(const std::vector<std::string>& args, const fs::path& log,
                    const std::vector<std::string>& env = {}) {
  return spawn_shoal(args, log, true, env);
}

// The children of `pid` (from /proc).
std::vector<pid_t> children_of(pid_t pid) {
  std::vector<pid_t> out;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.empty() || !std::all_of(name.begin(), name.end(), ::isdigit)) continue;
    const std::string stat = slurp(e.path() / "stat");
    const std::size_t close = stat.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream in(stat.substr(close + 2));
    std::string state;
    long ppid = 0;
    in >> state >> ppid;
    if (ppid == pid) out.push_back(static_cast<pid_t>(std::stol(name)));
  }
  return out;
}

// The state letter of /proc/PID/stat ('R', 'S', 'T' stopped, 'Z' ended but not reaped, ...).
char process_state(pid_t pid) {
  const std::string s = slurp("/proc/" + std::to_string(pid) + "/stat");
  const std::size_t close = s.rfind(')');
  return close != std::string::npos && close + 2 < s.size() ? s[close + 2] : '?';
}

bool renderer_available() {
  const Result r = run_shoal({"run", kPredator, "--out", fs::temp_directory_path() / "shoal_run_probe_render",
                              "--video", "/nonexistent-dir/x.mp4", "--quiet", "--no-plots"});
  fs::remove_all(fs::temp_directory_path() / "shoal_run_probe_render");
  return r.out.find("this build has no renderer") == std::string::npos;
}

}  // namespace

// Class 12: SIGTERM to shoal's process group and to its ffmpeg together (what systemd or a cgroup
// stop does): exit 143, run.json "interrupted" with a checkpoint, and the MP4 kept if ffmpeg
// finalised it as a whole file (listed in run.json) or removed with a one-line note; `resume`
// then completes the run.
TEST(RobustRun, SigtermToShoalAndFfmpegTogetherIsAnOrderlyStop) {
  if (!renderer_available()) GTEST_SKIP() << "no renderer in this build";
  for (int trial = 0; trial < 2; ++trial) {
    const fs::path d = temp_dir("cgroup_stop_" + std::to_string(trial)), mp4 = d / "run.mp4";
    const pid_t pid = spawn_session(
        {"run", kPredator, "--out", d.string(), "--video", mp4.string(), "--no-plots", "--quiet", "--threads", "1",
         "--set", "scene.duration=600", "--set", "video.width=320", "--set", "video.height=240"},
        d.string() + ".log");
    ASSERT_TRUE(wait_for(pid, d / "run.mp4.partial")) << slurp(d.string() + ".log");
    std::this_thread::sleep_for(std::chrono::milliseconds(trial == 0 ? 1500 : 300));
    const std::vector<pid_t> kids = children_of(pid);
    ASSERT_FALSE(kids.empty()) << "no ffmpeg under shoal";
    kill(-pid, SIGTERM);
    for (const pid_t k : kids) kill(k, SIGTERM);
    const int code = wait_exit(pid);
    const std::string log = slurp(d.string() + ".log");
    EXPECT_EQ(code, 143) << log;
    EXPECT_EQ(log.find("error"), std::string::npos) << log;
    const auto j = nlohmann::json::parse(std::ifstream(d / "run.json"));
    EXPECT_EQ(j["status"], "interrupted");
    EXPECT_EQ(j["signal"], "SIGTERM");
    EXPECT_TRUE(fs::exists(d / "checkpoint.bin"));
    EXPECT_FALSE(fs::exists(d / "run.mp4.partial"));
    bool listed = false;
    for (const auto& f : j["files"]) listed = listed || f["role"] == "video";
    if (fs::exists(mp4)) {
      EXPECT_TRUE(listed) << "a kept video is listed in run.json";
      EXPECT_NE(log.find("finalised the video; kept"), std::string::npos) << log;
      const std::string mp4s = slurp(mp4);
      EXPECT_NE(mp4s.find("moov"), std::string::npos) << "the kept video has no moov box";
      EXPECT_EQ(mp4s.compare(4, 4, "ftyp"), 0);
    } else {
      EXPECT_FALSE(listed);
      EXPECT_NE(log.find("before the video was whole; removed"), std::string::npos) << log;
    }
    const Result r = run_shoal({"resume", d.string(), "--no-plots", "--quiet"});
    EXPECT_EQ(r.code, 0) << r.out;
    EXPECT_EQ(nlohmann::json::parse(std::ifstream(d / "run.json"))["status"], "complete");
    fs::remove_all(d);
    fs::remove(d.string() + ".log");
  }
}

// Class 3, the untested part: a deliberate third signal during the orderly stop, or an orderly stop
// that takes longer than SHOAL_STOP_TIMEOUT, aborts; run.json records it ("aborted", with the
// reason and the run id), the exit is 128 + the first signal, and the last periodic checkpoint
// still resumes. The stop is made slow by freezing shoal (SIGSTOP) right after the first signal
// was handled, so the test does not depend on the machine's speed.
TEST(RobustRun, AThirdSignalOrAStopTimeoutAbortsAndIsRecorded) {
  for (const bool timeout : {false, true}) {
    const fs::path d = temp_dir(timeout ? "abort_timeout" : "abort_third");
    std::vector<std::string> args = long_run(d);
    if (timeout) {  // steps of tens of ms, a short run (the resume below runs the rest)
      args[9] = "scene.duration=15";
      args[11] = "5";
      args.insert(args.end(), {"--set", "fleet.count=5000"});
    }
    // The first TERM must be taken before the freeze, and the orderly stop it starts must not end
    // before the freeze: on a loaded machine this test can be descheduled long enough for the
    // stop to finish first. Then the precondition failed (not the code under test): try again.
    pid_t pid = -1;
    for (int attempt = 0; attempt < 5; ++attempt) {
      fs::remove_all(d);
      pid = spawn_session(args, d.string() + ".log", {timeout ? "SHOAL_STOP_TIMEOUT=1" : "SHOAL_STOP_TIMEOUT=300"});
      ASSERT_TRUE(wait_for(pid, d / "checkpoint.bin")) << slurp(d.string() + ".log");
      kill(pid, SIGTERM);
      // Wait until the handler ran to its end: it says so on stderr after it armed the stop timer.
      // (Standard signals do not queue: a TERM still pending would merge with the third one. And a
      // handler frozen before it armed the timer would start the timer only after SIGCONT.)
      const std::string ack = "shoal: SIGTERM received: stopping at the next step boundary";
      const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(30);
      while (slurp(d.string() + ".log").find(ack) == std::string::npos && std::chrono::steady_clock::now() < give_up)
        std::this_thread::sleep_for(std::chrono::microseconds(50));
      ASSERT_NE(slurp(d.string() + ".log").find(ack), std::string::npos) << slurp(d.string() + ".log");
      kill(pid, SIGSTOP);
      char state = '?';
      for (int i = 0; i < 100000 && (state = process_state(pid)) != 'T' && state != 'Z'; ++i)
        std::this_thread::sleep_for(std::chrono::microseconds(20));
      if (state == 'T') break;
      wait_exit(pid);  // the stop ended before the freeze
      pid = -1;
    }
    ASSERT_GT(pid, 0) << "five attempts: the orderly stop always ended before the freeze";
    std::this_thread::sleep_for(std::chrono::milliseconds(timeout ? 2500 : 100));
    if (!timeout) {
      kill(pid, SIGINT);   // the second: absorbed
      kill(pid, SIGTERM);  // the third: aborts
    }
    kill(pid, SIGCONT);
    const int code = wait_exit(pid);
    const std::string log = slurp(d.string() + ".log");
    EXPECT_EQ(code, 143) << log;
    EXPECT_NE(log.find(timeout ? "stop aborted (the orderly stop took too long); run.json records it"
                               : "stop aborted (a third signal during the orderly stop); run.json records it"),
              std::string::npos)
        << log;
    const auto j = nlohmann::json::parse(std::ifstream(d / "run.json"));
    EXPECT_EQ(j["status"], "aborted");
    EXPECT_EQ(j["signal"], "SIGTERM");
    EXPECT_EQ(j["abort_reason"], timeout ? "the orderly stop took too long" : "a third signal during the orderly stop");
    EXPECT_EQ(j["run_id"].get<std::string>().size(), 32u);
    const Result r = run_shoal({"resume", d.string(), "--no-plots", "--quiet"});
    EXPECT_EQ(r.code, 0) << r.out;
    fs::remove_all(d);
    fs::remove(d.string() + ".log");
  }
}
