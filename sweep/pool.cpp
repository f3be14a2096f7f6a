#include "sweep/pool.hpp"

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <thread>

#include "core/output.hpp"

extern char** environ;

namespace shoal::sweep {

namespace fs = std::filesystem;

namespace {

// Starts argv[0] with `env`, stdout and stderr appended to `log`, stdin /dev/null. The child has
// its own process group (a Ctrl-C on the terminal reaches the sweep only, which forwards it once)
// and gets SIGTERM if the sweep dies, so it stops at a step boundary with a checkpoint.
pid_t spawn(const std::vector<std::string>& argv, const std::vector<std::string>& env, const fs::path& log) {
  std::vector<char*> args, envp;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  for (const std::string& e : env) envp.push_back(const_cast<char*>(e.c_str()));
  envp.push_back(nullptr);
  const int log_fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (log_fd < 0) throw sim::OutputError(log.string() + ": cannot open: " + std::strerror(errno));
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid == 0) {
    // Only async-signal-safe calls until exec.
    ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) _exit(143);  // the sweep died before prctl
    sigset_t none;
    sigemptyset(&none);
    ::sigprocmask(SIG_SETMASK, &none, nullptr);
    const int null_fd = ::open("/dev/null", O_RDONLY);
    if (null_fd >= 0) ::dup2(null_fd, 0);
    ::dup2(log_fd, 1);
    ::dup2(log_fd, 2);
    ::execve(args[0], args.data(), envp.data());
    _exit(127);
  }
  const int err = errno;
  ::close(log_fd);
  if (pid < 0) throw sim::OutputError(std::string("cannot start a member: fork failed: ") + std::strerror(err));
  return pid;
}

// The last line a member wrote to its log from byte `from` on: its "shoal: error:" line if any.
std::string last_error_line(const fs::path& log, std::uint64_t from) {
  std::ifstream in(log, std::ios::binary);
  in.seekg(static_cast<std::streamoff>(from));
  std::string line, last, error;
  while (std::getline(in, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    if (line.empty()) continue;
    last = line;
    if (line.rfind("shoal: error: ", 0) == 0) error = line.substr(14);
  }
  return error.empty() ? last : error;
}

std::vector<std::string> member_argv(const Context& c, std::int64_t m, Action a) {
  std::vector<std::string> argv{c.exe};
  const fs::path dir = c.member_dir(m);
  if (a == Action::kResume) {
    argv.insert(argv.end(), {"resume", dir.string()});
  } else {
    argv.insert(argv.end(), {"run", fs::absolute(c.plan.scene).lexically_normal().string(), "--out", dir.string()});
    for (const std::string& o : c.plan.members[static_cast<std::size_t>(m)].overrides)
      argv.insert(argv.end(), {"--set", o});
  }
  argv.insert(argv.end(), {"--quiet", "--no-plots", "--threads", std::to_string(c.threads)});
  if (c.plan.checkpoint_every > 0)
    argv.insert(argv.end(), {"--checkpoint-every", std::to_string(c.plan.checkpoint_every)});
  return argv;
}

}  // namespace

fs::path Context::member_dir(std::int64_t m) const {
  return out / sim::member_name(m, static_cast<std::int64_t>(plan.members.size()));
}

fs::path Context::log_path(std::int64_t m) const {
  return out / "logs" / (sim::member_name(m, static_cast<std::int64_t>(plan.members.size())) + ".log");
}

std::string self_exe() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("shoal") : p.string();
}

std::vector<std::string> child_environment() {
  std::vector<std::string> env;
  for (char** e = environ; e && *e; ++e) {
    const std::string_view v(*e);
    if (v.starts_with("OMPI_") || v.starts_with("PMIX_") || v.starts_with("PMI_") || v.starts_with("OPAL_") ||
        v.starts_with("PRTE_"))
      continue;
    env.emplace_back(v);
  }
  return env;
}

int cpu_count() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0) return std::max(1, CPU_COUNT(&set));
  return std::max(1u, std::thread::hardware_concurrency());
}

void Pool::start(std::int64_t m, Action a) {
  Child ch{-1, m, Clock::now(), 0, false};
  try {
    const fs::path dir = c_.member_dir(m);
    std::error_code ec;
    if (a == Action::kFresh && fs::exists(dir, ec)) {
      fs::remove_all(dir, ec);
      if (ec) throw sim::OutputError(dir.string() + ": cannot empty: " + ec.message());
    }
    ch.log_from = fs::exists(c_.log_path(m), ec) ? fs::file_size(c_.log_path(m), ec) : 0;
    ch.pid = spawn(member_argv(c_, m, a), c_.env, c_.log_path(m));
  } catch (const std::exception& e) {
    failed_.push_back({m, 1, 0.0, e.what(), 0});
    return;
  }
  running_.push_back(ch);
}

std::vector<Finished> Pool::reap() {
  std::vector<Finished> done = std::move(failed_);
  failed_.clear();
  for (std::size_t i = 0; i < running_.size();) {
    int st = 0;
    const pid_t r = ::waitpid(running_[i].pid, &st, WNOHANG);
    if (r == 0 || (r < 0 && errno == EINTR)) {
      ++i;
      continue;
    }
    Finished f;
    f.member = running_[i].member;
    f.exit_code = r < 0 ? 127 : WIFEXITED(st) ? WEXITSTATUS(st) : 128 + (WIFSIGNALED(st) ? WTERMSIG(st) : 0);
    f.wall = std::chrono::duration<double>(Clock::now() - running_[i].start).count();
    if (f.exit_code != 0 && f.exit_code != 130 && f.exit_code != 143)
      f.error = last_error_line(c_.log_path(f.member), running_[i].log_from);
    done.push_back(std::move(f));
    running_.erase(running_.begin() + static_cast<std::ptrdiff_t>(i));
  }
  return done;
}

void Pool::forward(int sig) {
  for (Child& ch : running_) {
    if (!ch.signalled) ::kill(ch.pid, sig);
    ch.signalled = true;
  }
}

}  // namespace shoal::sweep
