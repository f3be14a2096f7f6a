#pragma once
// Helpers shared by the test suites: scenes from the repository or from text, and the shoal binary
// (and other commands) run as a child process: through the shell, or forked with output to a log.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

#include "scene/scene.hpp"

namespace shoal::test {

/// Loads scenes/<rel> from the source tree with overrides.
inline sim::Scene repo_scene(const std::string& rel, const std::vector<std::string>& sets = {}) {
  return sim::load_scene(std::string(SHOAL_SOURCE_DIR) + "/scenes/" + rel, sets);
}

/// A single agent at (x, y, theta_deg) tracking a line from (rx, ry) at rtheta_deg with speed v.
inline std::string single_agent_toml(double x, double y, double theta_deg, double rx, double ry, double rtheta_deg,
                                     double v, const std::string& extra = "") {
  return "[scene]\nduration = 40.0\n" + extra + "\n[fleet]\nlayout = \"list\"\n[navigation]\nenabled = false\n" +
         "[[agents]]\nx = " + std::to_string(x) + "\ny = " + std::to_string(y) +
         "\ntheta_deg = " + std::to_string(theta_deg) + "\nref_x = " + std::to_string(rx) +
         "\nref_y = " + std::to_string(ry) + "\nref_theta_deg = " + std::to_string(rtheta_deg) +
         "\nref_v = " + std::to_string(v) + "\nref_w = 0.0\n";
}

/// A command's exit code and what it printed.
struct Result {
  int code;
  std::string out;
};

/// Runs `cmd` through the shell (popen): its exit code (-1 if it did not exit) and its stdout only.
inline Result sh_stdout(const std::string& cmd) {
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf{};
  while (std::size_t n = fread(buf.data(), 1, buf.size(), p)) out.append(buf.data(), n);
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

/// sh_stdout with stderr folded in: out is stdout and stderr together.
inline Result sh(const std::string& cmd) { return sh_stdout(cmd + " 2>&1"); }

/// The shoal binary under test with `args` (through the shell), stdout and stderr together.
inline Result shoal_cli(const std::string& args) { return sh(std::string(SHOAL_BINARY) + " " + args); }

/// <temp>/<prefix><name>_<pid>, removed if it exists (not created).
inline std::filesystem::path fresh_temp_dir(const std::string& prefix, const std::string& name) {
  std::filesystem::path d = std::filesystem::temp_directory_path() / (prefix + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  return d;
}

/// The bytes of file `f` ("" if it cannot be read).
inline std::string slurp(const std::filesystem::path& f) {
  std::ifstream in(f, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// The number of '\n' in `s`.
inline std::size_t lines(const std::string& s) {
  return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n'));
}

/// Starts argv[0] (a path, or a name looked up in PATH) with the rest of argv as its arguments,
/// stdout and stderr to `log`; `session`: in a session (and process group) of its own, as a service
/// manager does; `env`: NAME=VALUE pairs added to its environment. Returns its pid.
inline pid_t spawn(const std::vector<std::string>& argv, const std::filesystem::path& log, bool session = false,
                   const std::vector<std::string>& env = {}) {
  const pid_t pid = fork();
  if (pid == 0) {
    if (session) setsid();
    for (const std::string& e : env) putenv(const_cast<char*>(e.c_str()));
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, 1);
    dup2(fd, 2);
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execvp(args[0], args.data());
    _exit(127);
  }
  return pid;
}

/// spawn of the shoal binary under test with `args`.
inline pid_t spawn_shoal(const std::vector<std::string>& args, const std::filesystem::path& log, bool session = false,
                         const std::vector<std::string>& env = {}) {
  std::vector<std::string> argv{SHOAL_BINARY};
  argv.insert(argv.end(), args.begin(), args.end());
  return spawn(argv, log, session, env);
}

/// Waits for child `pid` to end: its exit code, or 128 + the signal that ended it.
inline int wait_exit(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

/// wait_exit for at most `timeout_s` seconds: past that the child is killed (SIGKILL) and the
/// result is -9999 (hung).
inline int wait_exit_or_kill(pid_t pid, int timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(timeout_s);
  int status = 0;
  while (waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      return -9999;  // hung
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

/// Waits until `f` exists (at most 120 s) while child `pid` runs; false if it ended first (it is
/// then reaped) or the time ran out.
inline bool wait_for(pid_t pid, const std::filesystem::path& f) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (!std::filesystem::exists(f)) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) return false;
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

}  // namespace shoal::test
