// The command line as users and scripts see it: exit codes, one-line errors, outputs on disk.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

namespace fs = std::filesystem;

namespace {

struct Result {
  int code;
  std::string out;  // stdout and stderr together
};

Result shoal(const std::string& args) {
  const std::string cmd = std::string(SHOAL_BINARY) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf{};
  while (std::size_t n = fread(buf.data(), 1, buf.size(), p)) out.append(buf.data(), n);
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

fs::path temp_dir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("shoal_cli_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

const std::string kQ1 = std::string(SHOAL_SOURCE_DIR) + "/scenes/thesis/single_q1.toml";

}  // namespace

TEST(Cli, HelpAndVersion) {
  EXPECT_EQ(shoal("--help").code, 0);
  const Result v = shoal("--version");
  EXPECT_EQ(v.code, 0);
  EXPECT_EQ(v.out.rfind("shoal ", 0), 0u) << v.out;
}

TEST(Cli, RunWritesEveryOutput) {
  const fs::path d = temp_dir("run");
  const Result r = shoal("run " + kQ1 + " --quiet --no-plots --out " + d.string() + " --set scene.duration=3");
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
  ASSERT_EQ(shoal("run " + kQ1 + " --quiet --no-plots --out " + d.string() + " --set scene.duration=1").code, 0);
  const Result again = shoal("run " + kQ1 + " --quiet --no-plots --out " + d.string() + " --set scene.duration=1");
  EXPECT_EQ(again.code, 1);
  EXPECT_NE(again.out.find("not empty (use --force"), std::string::npos) << again.out;
  EXPECT_EQ(shoal("run " + kQ1 + " --quiet --no-plots --force --out " + d.string() + " --set scene.duration=1").code, 0);
  fs::remove_all(d);
}

TEST(Cli, BadSceneOrSetIsOneLineAndExitCode2) {
  const fs::path d = temp_dir("bad");
  fs::create_directories(d);
  std::ofstream(d / "bad.toml") << "[scene]\ndt = -0.3\n";
  for (const std::string& args :
       {"run " + (d / "bad.toml").string(), "validate " + (d / "bad.toml").string(),
        "run " + kQ1 + " --set scene.dt=nan", "run " + kQ1 + " --set control.k7=1", "run " + d.string() + "/missing.toml", "run " + kQ1 + " --threads 0"}) {
    const Result r = shoal(args);
    EXPECT_EQ(r.code, 2) << args << "\n" << r.out;
    EXPECT_EQ(r.out.rfind("shoal: error: ", 0), 0u) << r.out;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  }
  EXPECT_FALSE(fs::exists("runs/unnamed"));
  fs::remove_all(d);
}

TEST(Cli, UnwritableOutputFolderIsAClearError) {
  const Result r = shoal("run " + kQ1 + " --quiet --no-plots --out /proc/shoal_cannot_write_here");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("/proc/shoal_cannot_write_here"), std::string::npos) << r.out;
}

TEST(Cli, ValidatePrintsTheResolvedSize) {
  const Result r = shoal("validate " + kQ1);
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("ok (1 agent, 200 steps"), std::string::npos) << r.out;
}
