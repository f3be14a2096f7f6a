// shoal sweep: the driver of an ensemble of runs. Each member is a child process of this binary
// (`shoal run` or `shoal resume`), so a crashing member cannot take the sweep down; members run
// --jobs at a time here, or are handed out one by one by rank 0 to every MPI rank (mpirun).
#include "sweep/sweep.hpp"

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "core/output.hpp"
#include "io/checkpoint.hpp"
#include "run/signals.hpp"
#include "shoal/version.hpp"
#include "sweep/sweep_plan.hpp"
#include "sweep/sweep_summary.hpp"
#ifdef SHOAL_HAVE_RENDER
#include "render/render_error.hpp"
#include "sweep/sweep_plots.hpp"
#endif
#ifdef SHOAL_HAVE_MPI
#include <mpi.h>
#endif

extern char** environ;

namespace shoal::app {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

/// A refusal before any member starts: one line, exit code `code`.
struct Refusal {
  int code;
  std::string message;
};

struct Options {
  std::string plan;
  std::string out;
  int jobs = 0;
  int threads = 0;
  bool quiet = false;
};

// ---- what to do with each member --------------------------------------------------------------

enum class Action : std::int32_t { kSkip = 0, kFresh = 1, kResume = 2 };

std::optional<nlohmann::json> read_run_json(const fs::path& dir) {
  std::ifstream in(dir / "run.json");
  if (!in) return std::nullopt;
  try {
    return nlohmann::json::parse(in);
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

std::string json_status(const std::optional<nlohmann::json>& j) {
  if (!j || !j->contains("status") || !(*j)["status"].is_string()) return "";
  return (*j)["status"].get<std::string>();
}

// A complete member is skipped; an interrupted one (or one killed after a periodic checkpoint) is
// resumed from its checkpoint; anything else (failed, killed before any checkpoint, never run) is
// run again from the start in an emptied folder.
Action action_for(const fs::path& dir) {
  std::error_code ec;
  if (!fs::exists(dir, ec) || fs::is_empty(dir, ec)) return Action::kFresh;
  const std::string status = json_status(read_run_json(dir));
  if (status == "complete" && fs::exists(dir / "metrics.csv", ec)) return Action::kSkip;
  if (status != "failed" && fs::exists(dir / sim::kCheckpointName, ec)) return Action::kResume;
  return Action::kFresh;
}

// ---- child processes ----------------------------------------------------------------------------

std::string self_exe() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("shoal") : p.string();
}

// Our environment without the MPI launcher's variables, so that a member never takes itself for
// an MPI rank.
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

/// How one member process ended.
struct Finished {
  std::int64_t member = -1;
  int exit_code = -1;  // 128 + signal when killed; -2: not started (the sweep was stopping)
  double wall = 0;     // s
  std::string error;   // its last error line
  int rank = 0;        // the MPI rank that ran it
};

/// What every member needs to know about the sweep.
struct Context {
  sim::SweepPlan plan;
  fs::path out;
  std::string exe;
  int threads = 1;
  bool quiet = false;
  std::vector<std::string> env;

  fs::path member_dir(std::int64_t m) const {
    return out / sim::member_name(m, static_cast<std::int64_t>(plan.members.size()));
  }
  fs::path log_path(std::int64_t m) const {
    return out / "logs" / (sim::member_name(m, static_cast<std::int64_t>(plan.members.size())) + ".log");
  }
};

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

/// The members this process runs at once.
class Pool {
 public:
  Pool(const Context& c, int slots) : c_(c), slots_(slots) {}
  bool has_slot() const { return static_cast<int>(running_.size()) < slots_; }
  bool empty() const { return running_.empty(); }

  /// Starts member m (a fresh run gets an emptied folder); a member that cannot start is
  /// reported by the next reap().
  void start(std::int64_t m, Action a) {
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

  /// Members that ended since the last call.
  std::vector<Finished> reap() {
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

  /// Sends `sig` once to every running member: each stops at its next step boundary and writes
  /// a checkpoint.
  void forward(int sig) {
    for (Child& ch : running_) {
      if (!ch.signalled) ::kill(ch.pid, sig);
      ch.signalled = true;
    }
  }

 private:
  struct Child {
    pid_t pid;
    std::int64_t member;
    Clock::time_point start;
    std::uint64_t log_from;
    bool signalled;
  };
  const Context& c_;
  int slots_;
  std::vector<Child> running_;
  std::vector<Finished> failed_;
};

const char* status_of_exit(int code) {
  switch (code) {
    case 0:
      return "complete";
    case 1:
      return "failed";
    case 2:
      return "refused";
    case 130:
    case 143:
      return "interrupted";
    case -2:
      return "not started";
    default:
      return code > 128 ? "killed" : "failed";
  }
}

void report(const Context& c, const Finished& f, std::size_t done, std::size_t all) {
  if (c.quiet) return;
  const std::string where = f.rank > 0 ? " on rank " + std::to_string(f.rank) : std::string();
  std::fprintf(stderr, "sweep: %s %s in %.1f s%s (%zu/%zu)%s%s\n",
               sim::member_name(f.member, static_cast<std::int64_t>(c.plan.members.size())).c_str(),
               status_of_exit(f.exit_code), f.wall, where.c_str(), done, all, f.error.empty() ? "" : ": ",
               f.error.c_str());
}

// ---- the sweep folder --------------------------------------------------------------------------

nlohmann::ordered_json members_json(const sim::SweepPlan& plan) {
  nlohmann::ordered_json ms = nlohmann::ordered_json::array();
  const auto n = static_cast<std::int64_t>(plan.members.size());
  for (const sim::SweepMember& m : plan.members)
    ms.push_back(
        {{"folder", sim::member_name(m.index, n)}, {"point", m.point}, {"seed", m.seed}, {"set", m.overrides}});
  return ms;
}

std::string file_sha256(const fs::path& p) {
  // The base scene's digest, as its members' run.json record it.
  return sim::load_scene(p).sha256;
}

// Makes the sweep folder ready: a new one gets sweep.json, plan.toml and logs/; an existing one
// must hold a sweep of the same members of the same base scene. Locks it against a second sweep.
void prepare_sweep_dir(const Context& c, int& lock_fd) {
  const fs::path sweep_json = c.out / "sweep.json";
  const std::string scene_sha = file_sha256(c.plan.scene);
  std::error_code ec;
  if (fs::exists(c.out, ec) && !fs::is_empty(c.out, ec)) {
    std::ifstream in(sweep_json);
    if (!in)
      throw Refusal{2, c.out.string() + ": folder exists, is not empty and holds no sweep.json (not a sweep folder)"};
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(in);
    } catch (const std::exception&) {
      throw Refusal{2, sweep_json.string() + ": not readable JSON"};
    }
    if (!j.contains("members") || j["members"] != nlohmann::json(members_json(c.plan)))
      throw Refusal{2, c.out.string() + ": holds a sweep of other members (the plan changed); use another --out"};
    if (!j.contains("scene_sha256") || j["scene_sha256"] != scene_sha)
      throw Refusal{2, c.out.string() + ": its members ran another version of " + c.plan.scene.string() +
                           " (the base scene changed); use another --out"};
  }
  // The sweep folder holds no run outputs of its own (only member folders): create it, check it.
  fs::create_directories(c.out / "logs", ec);
  if (ec) throw sim::OutputError(c.out.string() + ": cannot create the sweep folder: " + ec.message());
  if (::access(c.out.c_str(), W_OK) != 0)
    throw sim::OutputError(c.out.string() + ": sweep folder is not writable: " + std::strerror(errno));
  lock_fd = ::open((c.out / ".lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd < 0 || ::flock(lock_fd, LOCK_EX | LOCK_NB) != 0)
    throw Refusal{1, c.out.string() + ": another shoal sweep is running in this folder"};
  if (!fs::exists(sweep_json, ec)) {
    nlohmann::ordered_json j;
    j["shoal_version"] = kVersion;
    j["git_revision"] = kGitRevision;
    j["plan"] = c.plan.path.string();
    j["plan_sha256"] = c.plan.sha256;
    j["name"] = c.plan.name;
    j["scene"] = c.plan.scene.string();
    j["scene_sha256"] = scene_sha;
    j["seeds"] = c.plan.seeds;
    nlohmann::ordered_json varied = nlohmann::ordered_json::array();
    for (const sim::VariedKey& v : c.plan.varied)
      varied.push_back({{"key", v.key}, {"values", v.labels}, {"zipped", v.zipped}});
    j["varied"] = varied;
    j["members"] = members_json(c.plan);
    sim::write_file_atomic(c.out / "plan.toml", c.plan.text);
    sim::write_file_atomic(sweep_json, j.dump(2) + "\n");
  }
}

// What runs.csv says about member m, from its folder (and how its process ended, if it ran now).
sim::MemberRecord record_of(const Context& c, std::int64_t m, const std::optional<Finished>& f) {
  sim::MemberRecord r;
  const fs::path dir = c.member_dir(m);
  const std::optional<nlohmann::json> j = read_run_json(dir);
  const std::string status = json_status(j);
  r.wall_seconds = f ? f->wall : std::numeric_limits<double>::quiet_NaN();
  if (j && j->contains("wall_seconds") && (*j)["wall_seconds"].is_number())
    r.wall_seconds = (*j)["wall_seconds"].get<double>();
  std::error_code ec;
  if (status == "complete") {
    r.status = "complete";
    r.exit_code = 0;
    try {
      r.metrics = sim::member_metrics(dir / "metrics.csv");
    } catch (const std::exception& e) {
      r.status = "failed";
      r.exit_code = 1;
      r.error = e.what();
    }
  } else if (status == "failed") {
    r.status = "failed";
    r.exit_code = 1;
    if (j->contains("error") && (*j)["error"].is_string()) r.error = (*j)["error"].get<std::string>();
  } else if (status == "interrupted") {
    r.status = "interrupted";
    r.exit_code = j->value("signal", std::string()) == "SIGTERM" ? 143 : 130;
  } else if (f && f->exit_code != -2) {
    r.status = f->exit_code > 128 ? "killed" : "failed";
    r.exit_code = f->exit_code;
    r.error =
        f->error.empty() && f->exit_code > 128 ? "killed by signal " + std::to_string(f->exit_code - 128) : f->error;
  } else if (fs::exists(dir, ec) && !fs::is_empty(dir, ec)) {
    r.status = "incomplete";  // started by an earlier sweep that was killed before it ended
  }
  return r;
}

int cpu_count() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0) return std::max(1, CPU_COUNT(&set));
  return std::max(1u, std::thread::hardware_concurrency());
}

// Writes runs.csv, summary.csv and the plots; returns the sweep's exit code.
int finish(const Context& c, const std::map<std::int64_t, Finished>& ran, int stop_sig) {
  std::vector<sim::MemberRecord> records;
  std::size_t complete = 0;
  for (const sim::SweepMember& m : c.plan.members) {
    const auto it = ran.find(m.index);
    records.push_back(record_of(c, m.index, it == ran.end() ? std::nullopt : std::optional<Finished>(it->second)));
    complete += records.back().status == "complete" ? 1 : 0;
  }
  sim::write_file_atomic(c.out / "runs.csv", sim::runs_csv(c.plan, records));
  sim::write_file_atomic(c.out / "summary.csv", sim::summary_csv(c.plan, records));
  std::printf("runs: %s\nsummary: %s\n", (c.out / "runs.csv").c_str(), (c.out / "summary.csv").c_str());
  if (complete > 0) {
#ifdef SHOAL_HAVE_RENDER
    try {
      for (const fs::path& f : render::write_sweep_plots(c.out / "plots", c.plan, sim::summarize(c.plan, records)))
        std::printf("plot: %s\n", f.c_str());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "shoal: warning: sweep plots not written: %s\n", e.what());
    }
#else
    std::fprintf(stderr,
                 "shoal: note: this build has no renderer; sweep plots skipped (summary.csv has the numbers)\n");
#endif
  }
  const std::size_t all = c.plan.members.size();
  if (stop_sig != 0) {
    std::fprintf(stderr,
                 "shoal: sweep interrupted by %s: %zu of %zu members complete, the others stopped at a step boundary "
                 "with a checkpoint or not started (continue with: shoal sweep %s --out %s)\n",
                 stop_sig == SIGTERM ? "SIGTERM" : "SIGINT", complete, all, c.plan.path.c_str(), c.out.c_str());
    return 128 + stop_sig;
  }
  std::printf("sweep: %zu of %zu members complete\n", complete, all);
  return complete == all ? 0 : 1;
}

// ---- running the members -----------------------------------------------------------------------

using Todo = std::vector<std::pair<std::int64_t, Action>>;

Todo todo_list(const Context& c, std::size_t& skipped) {
  Todo todo;
  skipped = 0;
  for (const sim::SweepMember& m : c.plan.members) {
    const Action a = action_for(c.member_dir(m.index));
    if (a == Action::kSkip)
      ++skipped;
    else
      todo.emplace_back(m.index, a);
  }
  return todo;
}

void pause() { std::this_thread::sleep_for(std::chrono::milliseconds(5)); }

// Members on this machine, `jobs` at a time; returns the signal that stopped the sweep, or 0.
int run_local(const Context& c, const Todo& todo, int jobs, std::map<std::int64_t, Finished>& ran) {
  Pool pool(c, jobs);
  std::size_t next = 0;
  int stopping = 0;
  while (true) {
    if (const int sig = sim::stop_signal(); sig != 0 && stopping == 0) {
      stopping = sig;
      pool.forward(sig);
    }
    while (stopping == 0 && next < todo.size() && pool.has_slot()) {
      pool.start(todo[next].first, todo[next].second);
      ++next;
    }
    for (Finished& f : pool.reap()) {
      ran[f.member] = f;
      report(c, f, ran.size(), todo.size());
    }
    if (pool.empty() && (stopping != 0 || next == todo.size())) return stopping;
    pause();
  }
}

#ifdef SHOAL_HAVE_MPI
// ---- MPI: rank 0 hands out members one at a time to every rank (itself included) ---------------

struct Msg {
  std::int64_t member;  // ready: the member that ended (-1: none); assign: the member (-1: no more)
  std::int32_t action;
  std::int32_t exit_code;
  double wall;
  char error[400];
};
constexpr int kTagReady = 1, kTagAssign = 2, kTagStop = 3, kTagStopRequest = 4;

Msg make_msg(const Finished* f, std::int64_t member, Action a) {
  Msg m{};
  m.member = f ? f->member : member;
  m.action = static_cast<std::int32_t>(a);
  m.exit_code = f ? f->exit_code : 0;
  m.wall = f ? f->wall : 0;
  if (f) std::snprintf(m.error, sizeof m.error, "%s", f->error.c_str());
  return m;
}

void send(const Msg& m, int to, int tag) { MPI_Send(&m, sizeof m, MPI_BYTE, to, tag, MPI_COMM_WORLD); }

bool probe(int tag, int& from) {
  int flag = 0;
  MPI_Status st;
  MPI_Iprobe(MPI_ANY_SOURCE, tag, MPI_COMM_WORLD, &flag, &st);
  from = st.MPI_SOURCE;
  return flag != 0;
}

Msg recv(int from, int tag) {
  Msg m{};
  MPI_Recv(&m, sizeof m, MPI_BYTE, from, tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  return m;
}

// Rank 0: dispatches and runs members; returns the signal that stopped the sweep, or 0.
int run_rank0(const Context& c, const Todo& todo, int jobs, int ranks, std::map<std::int64_t, Finished>& ran) {
  Pool pool(c, jobs);
  std::size_t next = 0;
  int stopping = 0;
  int open_remote = (ranks - 1) * jobs;  // worker slots not yet told "no more"
  auto stop_all = [&](int sig) {
    stopping = sig;
    pool.forward(sig);
    const Msg m = make_msg(nullptr, sig, Action::kSkip);
    for (int r = 1; r < ranks; ++r) send(m, r, kTagStop);
  };
  auto record = [&](const Finished& f) {
    if (f.exit_code == -2) return;  // handed out as the sweep stopped: not run
    ran[f.member] = f;
    report(c, f, ran.size(), todo.size());
  };
  while (true) {
    if (const int sig = sim::stop_signal(); sig != 0 && stopping == 0) stop_all(sig);
    int from = 0;
    while (probe(kTagStopRequest, from)) {
      const Msg m = recv(from, kTagStopRequest);
      if (stopping == 0) stop_all(static_cast<int>(m.member));
    }
    while (probe(kTagReady, from)) {
      const Msg m = recv(from, kTagReady);
      if (m.member >= 0) record(Finished{m.member, m.exit_code, m.wall, m.error, from});
      if (stopping == 0 && next < todo.size()) {
        send(make_msg(nullptr, todo[next].first, todo[next].second), from, kTagAssign);
        ++next;
      } else {
        send(make_msg(nullptr, -1, Action::kSkip), from, kTagAssign);
        --open_remote;
      }
    }
    while (stopping == 0 && next < todo.size() && pool.has_slot()) {
      pool.start(todo[next].first, todo[next].second);
      ++next;
    }
    for (const Finished& f : pool.reap()) record(f);
    if (pool.empty() && open_remote == 0 && (stopping != 0 || next == todo.size())) return stopping;
    pause();
  }
}

// Ranks 1..P-1: ask for members, run them, report them.
void run_worker(const Context& c, int jobs) {
  Pool pool(c, jobs);
  int waiting = jobs;  // "ready" messages without an answer yet
  bool closed = false;
  int stopping = 0;
  for (int s = 0; s < jobs; ++s) send(make_msg(nullptr, -1, Action::kSkip), 0, kTagReady);
  int open = jobs;
  while (true) {
    int from = 0;
    if (const int sig = sim::stop_signal(); sig != 0 && stopping == 0) {
      stopping = sig;
      pool.forward(sig);
      send(make_msg(nullptr, sig, Action::kSkip), 0, kTagStopRequest);
    }
    while (probe(kTagStop, from)) {
      const Msg m = recv(from, kTagStop);
      if (stopping == 0) {
        stopping = static_cast<int>(m.member);
        pool.forward(stopping);
      }
    }
    while (probe(kTagAssign, from)) {
      const Msg m = recv(from, kTagAssign);
      --waiting;
      if (m.member < 0) {
        --open;
        closed = open == 0;
      } else if (stopping != 0) {
        Finished f{m.member, -2, 0.0, "", 0};
        send(make_msg(&f, 0, Action::kSkip), 0, kTagReady);
        ++waiting;
      } else {
        pool.start(m.member, static_cast<Action>(m.action));
      }
    }
    for (const Finished& f : pool.reap()) {
      send(make_msg(&f, 0, Action::kSkip), 0, kTagReady);
      ++waiting;
    }
    if (closed && waiting == 0 && pool.empty()) return;
    pause();
  }
}

int env_int(const char* name, int fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::atoi(v) : fallback;
}

bool under_mpirun() {
  return std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMIX_RANK") || std::getenv("PMI_RANK");
}
#endif

// ---- the command ---------------------------------------------------------------------------------

int launcher_ranks() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "MPI_LOCALNRANKS"})
    if (const char* s = std::getenv(v)) return std::atoi(s);
  return 1;
}

Context make_context(const Options& o, int procs_per_node, int& jobs) {
  Context c;
  c.plan = sim::load_sweep_plan(o.plan);
  c.out = o.out.empty() ? fs::path("sweeps") / c.plan.name : fs::path(o.out);
  c.exe = self_exe();
  c.quiet = o.quiet;
  c.env = child_environment();
  jobs = o.jobs > 0 ? o.jobs : 1;
  // Cores of this process: its affinity mask, shared with the other ranks on this node when the
  // launcher did not bind them.
  int cores = cpu_count();
  if (procs_per_node > 1 && cores >= static_cast<int>(std::thread::hardware_concurrency()))
    cores = std::max(1, cores / procs_per_node);
  c.threads = o.threads > 0 ? o.threads : std::max(1, cores / jobs);
  return c;
}

void print_start(const Context& c, const Todo& todo, std::size_t skipped, int jobs, int ranks) {
  if (c.quiet) return;
  std::size_t resumed = 0;
  for (const auto& [m, a] : todo) resumed += a == Action::kResume ? 1 : 0;
  std::fprintf(stderr,
               "sweep %s: %zu members (%lld points x %zu seeds) in %s; %zu complete already, %zu to resume, %zu to "
               "run; %d rank%s x %d job%s x %d thread%s\n",
               c.plan.name.c_str(), c.plan.members.size(), static_cast<long long>(c.plan.points), c.plan.seeds.size(),
               c.out.c_str(), skipped, resumed, todo.size() - resumed, ranks, ranks == 1 ? "" : "s", jobs,
               jobs == 1 ? "" : "s", c.threads, c.threads == 1 ? "" : "s");
}

int sweep_local(const Options& o) {
  if (launcher_ranks() > 1)
    throw Refusal{2,
                  "this shoal was built without MPI: under mpirun every rank would run the whole sweep "
                  "(run it as one process, or build with libopenmpi-dev)"};
  int jobs = 1;
  Context c = make_context(o, 1, jobs);
  int lock_fd = -1;
  prepare_sweep_dir(c, lock_fd);
  std::size_t skipped = 0;
  const Todo todo = todo_list(c, skipped);
  print_start(c, todo, skipped, jobs, 1);
  sim::install_stop_handlers();
  std::map<std::int64_t, Finished> ran;
  const int sig = run_local(c, todo, jobs, ran);
  const int code = finish(c, ran, sig);
  ::close(lock_fd);
  return code;
}

#ifdef SHOAL_HAVE_MPI
int sweep_mpi(const Options& o) {
  MPI_Init(nullptr, nullptr);
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  // Every rank reads the plan (the same file); rank 0 alone speaks and prepares the folder.
  int code = 0;
  std::string message;
  int jobs = 1;
  Context c;
  int lock_fd = -1;
  try {
    c = make_context(o, env_int("OMPI_COMM_WORLD_LOCAL_SIZE", 1), jobs);
    if (rank == 0) prepare_sweep_dir(c, lock_fd);
  } catch (const Refusal& r) {
    code = r.code;
    message = r.message;
  } catch (const sim::SceneError& e) {
    code = 2;
    message = e.what();
  } catch (const std::exception& e) {
    code = 1;
    message = e.what();
  }
  int worst = 0;
  MPI_Allreduce(&code, &worst, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  if (worst != 0) {
    if (rank == 0)
      std::fprintf(stderr, "shoal: error: %s\n",
                   message.empty() ? "the plan was refused on another rank" : message.c_str());
    MPI_Finalize();
    return worst;
  }
  sim::install_stop_handlers();
  if (rank == 0) {
    std::size_t skipped = 0;
    const Todo todo = todo_list(c, skipped);
    print_start(c, todo, skipped, jobs, ranks);
    std::map<std::int64_t, Finished> ran;
    const int sig = run_rank0(c, todo, jobs, ranks, ran);
    try {
      code = finish(c, ran, sig);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "shoal: error: %s\n", e.what());
      code = 1;
    }
    ::close(lock_fd);
  } else {
    run_worker(c, jobs);
  }
  MPI_Bcast(&code, 1, MPI_INT, 0, MPI_COMM_WORLD);
  MPI_Finalize();
  return code;
}
#endif

int sweep_main(const Options& o) {
  try {
#ifdef SHOAL_HAVE_MPI
    if (under_mpirun()) return sweep_mpi(o);
#endif
    return sweep_local(o);
  } catch (const Refusal& r) {
    std::fprintf(stderr, "shoal: error: %s\n", r.message.c_str());
    return r.code;
  } catch (const sim::SceneError& e) {
    std::fprintf(stderr, "shoal: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "shoal: error: %s\n", e.what());
    return 1;
  }
}

}  // namespace

CLI::App* add_sweep_command(CLI::App& app) {
  auto opt = std::make_shared<Options>();
  CLI::App* s = app.add_subcommand("sweep", "run an ensemble of runs: seeds and parameter grids of a plan (TOML)");
  s->add_option("plan", opt->plan, "sweep plan file (TOML; docs/sweeps.md)")->required();
  s->add_option("--out", opt->out, "sweep folder (default: sweeps/<plan name>); run again to resume")
      ->check([](const std::string& v) { return v.empty() ? std::string("must not be empty") : std::string(); });
  s->add_option("--jobs", opt->jobs, "members run at once (per MPI rank; default 1)")->check(CLI::Range(1, 1024));
  s->add_option("--threads", opt->threads, "OpenMP threads per member (default: cores / jobs)")
      ->check(CLI::Range(1, 1024));
  s->add_flag("--quiet", opt->quiet, "no progress lines");
  s->callback([opt] {
    const int code = sweep_main(*opt);
    std::fflush(stdout);
    std::fflush(stderr);
    std::exit(code);
  });
  return s;
}

}  // namespace shoal::app
