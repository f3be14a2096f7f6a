// Robust runs through the command line: malformed input (exact line, exit code 2), SIGINT and
// SIGTERM midway (valid outputs, checkpoint, bitwise resume), full disks, the numerical guard,
// corrupt checkpoints and the HDF5 trajectory file.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <signal.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>
#include <vector>

#include "support.hpp"

namespace fs = std::filesystem;
using namespace shoal::test;

namespace {

const std::string kSource = SHOAL_SOURCE_DIR;
const std::string kPredator = kSource + "/scenes/thesis/predator_q1_49.toml";

fs::path temp_dir(const std::string& name) { return fresh_temp_dir("shoal_robust_", name); }

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream in(s);
  while (std::getline(in, cur, sep)) out.push_back(cur);
  return out;
}

// A CSV is valid: a header, then complete rows with as many fields, the last ending in '\n'.
// Returns the number of data rows.
std::size_t check_csv(const fs::path& f) {
  const std::string text = slurp(f);
  EXPECT_FALSE(text.empty()) << f;
  if (text.empty()) return 0;
  EXPECT_EQ(text.back(), '\n') << f << " ends mid-row";
  const std::vector<std::string> lines = split(text, '\n');
  const std::size_t fields = split(lines[0], ',').size();
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const std::size_t commas = static_cast<std::size_t>(std::count(lines[i].begin(), lines[i].end(), ','));
    EXPECT_EQ(commas + 1, fields) << f << " row " << i;
    if (commas + 1 != fields) break;
  }
  return lines.size() - 1;
}

// Runs shoal, and once `wait_for` appears sends `sig`; returns the exit code.
int run_and_signal(const std::vector<std::string>& args, const fs::path& wait_for, int sig, const fs::path& log) {
  const pid_t pid = spawn_shoal(args, log);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  int status = 0;
  while (!fs::exists(wait_for)) {
    if (waitpid(pid, &status, WNOHANG) == pid) return -1;  // ended before the signal could be sent
    if (std::chrono::steady_clock::now() > deadline) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  kill(pid, sig);
  return wait_exit(pid);
}

std::vector<std::string> run_args(const fs::path& out, const std::string& threads) {
  return {"run",       kPredator, "--out", out.string(),         "--no-plots",         "--quiet",
          "--threads", threads,   "--set", "scene.duration=240", "--checkpoint-every", "25"};
}

void expect_interrupted_outputs_valid(const fs::path& d, const fs::path& reference, const std::string& signal) {
  const auto j = nlohmann::json::parse(std::ifstream(d / "run.json"));
  EXPECT_EQ(j["status"], "interrupted");
  EXPECT_EQ(j["signal"], signal);
  const std::int64_t done = j["steps_completed"];
  EXPECT_GT(done, 0);
  EXPECT_LT(done, 800);
  EXPECT_TRUE(fs::exists(d / "checkpoint.bin"));
  for (const auto& e : fs::directory_iterator(d)) EXPECT_NE(e.path().extension(), ".partial") << e.path();
  // Every CSV is complete up to the last step, and is a prefix of the uninterrupted run's file.
  EXPECT_EQ(check_csv(d / "metrics.csv"), static_cast<std::size_t>(done + 1));  // t = 0 and every step
  EXPECT_EQ(check_csv(d / "agents.csv"), static_cast<std::size_t>(49 * (done + 1)));
  EXPECT_EQ(check_csv(d / "predator.csv"), static_cast<std::size_t>(done + 1));
  for (const char* f : {"agents.csv", "metrics.csv", "predator.csv"}) {
    const std::string part = slurp(d / f), whole = slurp(reference / f);
    EXPECT_EQ(whole.compare(0, part.size(), part), 0) << f << " is not a prefix of the uninterrupted run";
  }
}

}  // namespace

// Every malformed scene and --set value of tests/corpus/expected.tsv gives exactly its line and code.
TEST(RobustCli, MalformedScenesAndSetValuesGiveTheirExactError) {
  std::ifstream in(kSource + "/tests/corpus/expected.tsv");
  ASSERT_TRUE(in);
  int cases = 0;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    const std::vector<std::string> f = split(line, '\t');
    ASSERT_EQ(f.size(), 4u) << line;
    std::string file, args;
    if (f[0] == "scene") {
      file = kSource + "/tests/corpus/" + f[1];
      ASSERT_TRUE(fs::exists(file)) << file;
      args = "validate " + file;
    } else {
      args = "validate " + kSource + "/scenes/thesis/single_q1.toml --set '" + f[1] + "'";
    }
    std::string want = f[3];
    for (std::size_t at; (at = want.find("{file}")) != std::string::npos;) want.replace(at, 6, file);
    const Result r = shoal_cli(args);
    EXPECT_EQ(r.code, std::stoi(f[2])) << args << "\n" << r.out;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << args << "\n" << r.out;
    const std::string got = r.out.substr(0, r.out.size() - 1);
    if (want.size() > 3 && want.compare(want.size() - 3, 3, "...") == 0)
      EXPECT_EQ(got.rfind(want.substr(0, want.size() - 3), 0), 0u) << args << "\n" << got;
    else
      EXPECT_EQ(got, want) << args;
    ++cases;
  }
  EXPECT_GE(cases, 50);
  // Every file of the corpus has its expectation.
  const std::string table = slurp(kSource + "/tests/corpus/expected.tsv");
  for (const auto& e : fs::directory_iterator(kSource + "/tests/corpus")) {
    if (e.path().extension() == ".toml") {
      EXPECT_NE(table.find("scene\t" + e.path().filename().string() + "\t"), std::string::npos) << e.path();
    }
  }
}

// SIGINT midway: exit 130, every output valid and a prefix of the uninterrupted run, then resume
// (on another thread count) reproduces the uninterrupted run's files byte for byte.
TEST(RobustCli, SigintMidwayThenResumeIsBitwiseTheUninterruptedRun) {
  const fs::path ref = temp_dir("ref"), d = temp_dir("int");
  const Result whole = shoal_cli("run " + kPredator + " --out " + ref.string() +
                                 " --no-plots --quiet --threads 1 --set scene.duration=240");
  ASSERT_EQ(whole.code, 0) << whole.out;

  const int code = run_and_signal(run_args(d, "2"), d / "checkpoint.bin", SIGINT, d.string() + ".log");
  ASSERT_NE(code, -1) << "the run ended before it could be interrupted";
  ASSERT_EQ(code, 130) << slurp(d.string() + ".log");
  const std::string log = slurp(d.string() + ".log");
  EXPECT_NE(log.find("shoal: interrupted by SIGINT after navigation step "), std::string::npos) << log;
  EXPECT_NE(log.find("shoal resume " + d.string()), std::string::npos) << log;
  expect_interrupted_outputs_valid(d, ref, "SIGINT");

  const Result resumed = shoal_cli("resume " + d.string() + " --no-plots --quiet --threads 1");
  ASSERT_EQ(resumed.code, 0) << resumed.out;
  for (const char* f : {"agents.csv", "metrics.csv", "predator.csv"})
    EXPECT_TRUE(slurp(d / f) == slurp(ref / f)) << f << " differs from the uninterrupted run";
  // The summary (accumulated over the run: minimum separation, reach time) matches too.
  auto summary = [](const std::string& out) {  // without the first line (wall time)
    const std::size_t from = out.find('\n');
    return out.substr(from, out.find("outputs:") - from);
  };
  EXPECT_EQ(summary(resumed.out), summary(whole.out));
  const auto j = nlohmann::json::parse(std::ifstream(d / "run.json"));
  EXPECT_EQ(j["status"], "complete");
  EXPECT_GT(j["resumed_from_step"].get<int>(), 0);
  EXPECT_FALSE(fs::exists(d / "checkpoint.bin"));
  const Result again = shoal_cli("resume " + d.string());
  EXPECT_EQ(again.code, 2);
  EXPECT_NE(again.out.find("checkpoint.bin: no checkpoint"), std::string::npos) << again.out;
  fs::remove_all(ref);
  fs::remove_all(d);
  fs::remove(d.string() + ".log");
}

// SIGTERM: exit 143; a hard kill after a periodic checkpoint leaves .partial files that a resume
// cuts back to the checkpoint and completes bitwise.
TEST(RobustCli, SigtermAndHardKillResumeFromTheLastCheckpoint) {
  const fs::path ref = temp_dir("ref2"), d = temp_dir("term"), k = temp_dir("kill");
  ASSERT_EQ(shoal_cli("run " + kPredator + " --out " + ref.string() +
                      " --no-plots --quiet --threads 1 "
                      "--set scene.duration=240")
                .code,
            0);
  const int code = run_and_signal(run_args(d, "1"), d / "checkpoint.bin", SIGTERM, d.string() + ".log");
  ASSERT_EQ(code, 143) << slurp(d.string() + ".log");
  expect_interrupted_outputs_valid(d, ref, "SIGTERM");
  ASSERT_EQ(shoal_cli("resume " + d.string() + " --no-plots --quiet --threads 1").code, 0);
  EXPECT_TRUE(slurp(d / "agents.csv") == slurp(ref / "agents.csv"));

  // Killed hard (no chance to finish anything) on 2 threads, resumed on 1.

  const int killed = run_and_signal(run_args(k, "2"), k / "checkpoint.bin", SIGKILL, k.string() + ".log");
  ASSERT_EQ(killed, 128 + SIGKILL);
  EXPECT_FALSE(fs::exists(k / "agents.csv"));  // nothing looks complete
  EXPECT_TRUE(fs::exists(k / "agents.csv.partial"));
  const Result resumed = shoal_cli("resume " + k.string() + " --no-plots --quiet --threads 1");
  ASSERT_EQ(resumed.code, 0) << resumed.out;
  for (const char* f : {"agents.csv", "metrics.csv", "predator.csv"}) EXPECT_TRUE(slurp(k / f) == slurp(ref / f)) << f;
  for (const fs::path& p : {ref, d, k}) {
    fs::remove_all(p);
    fs::remove(p.string() + ".log");
  }
}

TEST(RobustCli, CorruptOrForeignCheckpointIsRefused) {
  const fs::path d = temp_dir("corrupt");
  const int code = run_and_signal(run_args(d, "1"), d / "checkpoint.bin", SIGINT, d.string() + ".log");
  ASSERT_EQ(code, 130);
  std::string ck = slurp(d / "checkpoint.bin");
  ck[ck.size() / 3] ^= 1;
  std::ofstream(d / "checkpoint.bin", std::ios::binary) << ck;
  Result r = shoal_cli("resume " + d.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "shoal: error: " + (d / "checkpoint.bin").string() +
                       ": checkpoint checksum mismatch (the file is corrupt)\n");
  std::ofstream(d / "checkpoint.bin", std::ios::binary) << "PK\x03\x04 not ours";
  r = shoal_cli("resume " + d.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out,
            "shoal: error: " + (d / "checkpoint.bin").string() + ": not a shoal checkpoint (wrong magic bytes)\n");
  fs::remove_all(d);
  fs::remove(d.string() + ".log");
}

// A file-size limit (ulimit -f): one line naming the file, exit 1, and no output left under its
// final name (a half-written file never looks complete).
TEST(RobustCli, FullDiskIsOneLineNamingTheFileAndLeavesNothingComplete) {
  for (const std::string& extra :
       {std::string(), std::string(" --checkpoint-every 5"), std::string(" --set output.format=hdf5")}) {
    const fs::path d = temp_dir("full");
    const Result r = sh("ulimit -f 512; " + std::string(SHOAL_BINARY) + " run " + kPredator + " --out " + d.string() +
                        " --no-plots --quiet --threads 1 --set scene.duration=240" + extra);
    EXPECT_EQ(r.code, 1) << extra << "\n" << r.out;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
    const std::string file = (d / (extra.find("hdf5") != std::string::npos ? "agents.h5" : "agents.csv")).string();
    EXPECT_EQ(r.out.rfind("shoal: error: " + file + ": ", 0), 0u) << r.out;
    EXPECT_NE(r.out.find("File too large"), std::string::npos) << r.out;
    for (const char* f : {"agents.csv", "agents.h5", "metrics.csv", "predator.csv", "run.json"})
      EXPECT_FALSE(fs::exists(d / f)) << extra << ": " << f << " looks complete";
    fs::remove_all(d);
  }
}

// A non-finite state stops the run naming the agent, the step and the column; the outputs are
// kept, complete, up to the step before.
TEST(RobustCli, NonFiniteStateStopsWithAgentStepAndColumn) {
  const fs::path d = temp_dir("nan");
  const Result r =
      shoal_cli("run " + kSource + "/scenes/thesis/single_q1.toml --out " + d.string() +
                " --no-plots --quiet --set scene.integrator=rk4 --set control.k1=1e6 --set scene.substeps=1 "
                "--set output.every=1");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  EXPECT_EQ(r.out.rfind("shoal: error: control failed at t = ", 0), 0u) << r.out;
  EXPECT_NE(r.out.find("agent 0: a non-finite value (column x of agent 0 = "), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(std::ifstream(d / "run.json"));
  EXPECT_EQ(j["status"], "failed");
  const std::int64_t kept = j["steps_completed"];
  EXPECT_NE(r.out.find("outputs kept up to navigation step " + std::to_string(kept)), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("(navigation step " + std::to_string(kept + 1) + ")"), std::string::npos) << r.out;
  EXPECT_EQ(check_csv(d / "metrics.csv"), static_cast<std::size_t>(kept + 1));
  EXPECT_EQ(check_csv(d / "agents.csv"), static_cast<std::size_t>(kept + 1));
  const std::string agents = slurp(d / "agents.csv");
  EXPECT_EQ(agents.find("nan"), std::string::npos);
  EXPECT_EQ(agents.find("inf"), std::string::npos);
  fs::remove_all(d);
}

namespace {

// Reads a (frames, agents) or (frames) dataset of agents.h5 as doubles.
std::vector<double> read_h5(const fs::path& f, const char* name, hsize_t dims[2]) {
  const hid_t file = H5Fopen(f.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  EXPECT_GE(file, 0) << f;
  const hid_t d = H5Dopen2(file, name, H5P_DEFAULT);
  const hid_t space = H5Dget_space(d);
  dims[0] = dims[1] = 1;
  H5Sget_simple_extent_dims(space, dims, nullptr);
  std::vector<double> v(dims[0] * dims[1]);
  H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  H5Sclose(space);
  H5Dclose(d);
  H5Fclose(file);
  return v;
}

}  // namespace

// output.format = "hdf5": agents.h5 holds the same numbers as agents.csv, frame by frame, and an
// interrupted HDF5 run resumes to the same datasets.
TEST(RobustCli, Hdf5TrajectoriesMatchTheCsvAndResume) {
  const fs::path csv = temp_dir("csv"), h5 = temp_dir("h5"), part = temp_dir("h5int");
  const std::string common = " --no-plots --quiet --threads 1 --set scene.duration=240";
  ASSERT_EQ(shoal_cli("run " + kPredator + " --out " + csv.string() + common).code, 0);
  const Result r = shoal_cli("run " + kPredator + " --out " + h5.string() + common + " --set output.format=hdf5");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_FALSE(fs::exists(h5 / "agents.csv"));
  hsize_t dims[2];
  const std::vector<double> x = read_h5(h5 / "agents.h5", "x", dims);
  EXPECT_EQ(dims[0], 801u);
  EXPECT_EQ(dims[1], 49u);
  const std::vector<double> mode = read_h5(h5 / "agents.h5", "mode", dims);
  const std::vector<double> t = read_h5(h5 / "agents.h5", "t", dims);
  EXPECT_EQ(dims[0], 801u);
  // Row r of agents.csv is frame r / 49, agent r % 49.
  const std::vector<std::string> rows = split(slurp(csv / "agents.csv"), '\n');
  ASSERT_EQ(rows.size(), 1 + 801u * 49u);
  for (std::size_t i = 1; i < rows.size(); i += 97) {
    const std::vector<std::string> f = split(rows[i], ',');
    const std::size_t frame = (i - 1) / 49, agent = (i - 1) % 49;
    EXPECT_EQ(std::stod(f[1]), t[frame]);
    EXPECT_EQ(std::stod(f[3]), x[frame * 49 + agent]) << "row " << i;
    EXPECT_EQ(std::stod(f[16]), mode[frame * 49 + agent]) << "row " << i;
  }
  EXPECT_EQ(shoal_cli("run " + kPredator + " --out " + h5.string() + common + " --set output.format=hdf5").code, 1);

  std::vector<std::string> args = run_args(part, "1");
  args.insert(args.end(), {"--set", "output.format=hdf5"});
  ASSERT_EQ(run_and_signal(args, part / "checkpoint.bin", SIGINT, part.string() + ".log"), 130);
  const std::vector<double> x_part = read_h5(part / "agents.h5", "x", dims);  // valid when interrupted
  EXPECT_LT(dims[0], 801u);
  ASSERT_EQ(shoal_cli("resume " + part.string() + " --no-plots --quiet --threads 1").code, 0);
  const std::vector<double> x_resumed = read_h5(part / "agents.h5", "x", dims);
  EXPECT_EQ(dims[0], 801u);
  EXPECT_TRUE(x_resumed == x);
  for (const char* name : {"theta", "u2", "ztheta", "mode", "step"}) {
    hsize_t a[2], b[2];
    EXPECT_TRUE(read_h5(part / "agents.h5", name, a) == read_h5(h5 / "agents.h5", name, b)) << name;
  }
  EXPECT_TRUE(slurp(part / "metrics.csv") == slurp(csv / "metrics.csv"));
  for (const fs::path& p : {csv, h5, part}) {
    fs::remove_all(p);
    fs::remove(p.string() + ".log");
  }
}
