// shoal sweep: the driver of an ensemble of runs, from the plan to its members' records. Each
// member is a child process of this binary (sweep/pool.hpp), run --jobs at a time here or handed
// out by rank 0 to every MPI rank (sweep/mpi_farm.hpp); this file decides what each member needs
// (skip, resume, run afresh), keeps the sweep folder (sweep.json, plan.toml, its lock) and writes
// runs.csv, summary.csv and the plots from the member folders.
#include "sweep/sweep.hpp"

#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "core/output.hpp"
#include "io/checkpoint.hpp"
#include "run/signals.hpp"
#include "shoal/version.hpp"
#include "sweep/sweep_plan.hpp"
#include "sweep/sweep_run.hpp"
#include "sweep/sweep_summary.hpp"
#ifdef SHOAL_HAVE_RENDER
#include "render/render_error.hpp"
#include "sweep/sweep_plots.hpp"
#endif
#ifdef SHOAL_HAVE_MPI
#include "sweep/mpi_farm.hpp"
#endif

namespace shoal::sweep {

namespace fs = std::filesystem;

namespace {

// ---- what to do with each member --------------------------------------------------------------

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

// ---- the command ---------------------------------------------------------------------------------

int launcher_ranks() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "MPI_LOCALNRANKS"})
    if (const char* s = std::getenv(v)) return std::atoi(s);
  return 1;
}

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
    short_pause();
  }
}

int sweep_local(const Options& o) {
  if (launcher_ranks() > 1)
    throw Refusal{2,
                  "this shoal was built without MPI: under mpirun every rank would run the whole sweep "
                  "(run it as one process, or build with libopenmpi-dev)"};
  int jobs = 1;
  Context c = make_context(o, 1, jobs);
  std::optional<sim::FolderLock> lock;
  prepare_sweep_dir(c, lock);
  std::size_t skipped = 0;
  const Todo todo = todo_list(c, skipped);
  print_start(c, todo, skipped, jobs, 1);
  sim::install_stop_handlers();
  std::map<std::int64_t, Finished> ran;
  const int sig = run_local(c, todo, jobs, ran);
  return finish(c, ran, sig);
}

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

// ---- the steps the MPI farm shares (sweep/sweep_run.hpp) ------------------------------------------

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

void prepare_sweep_dir(const Context& c, std::optional<sim::FolderLock>& lock) {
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
  // The project's folder lock (opened with O_NOFOLLOW: a planted link is refused); the same lock
  // file a run takes, so neither a second sweep nor a run writes the folder meanwhile.
  try {
    lock.emplace(c.out);
  } catch (const sim::FolderBusyError&) {
    throw Refusal{1, c.out.string() + ": another shoal sweep is running in this folder"};
  }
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

void report(const Context& c, const Finished& f, std::size_t done, std::size_t all) {
  if (c.quiet) return;
  const std::string where = f.rank > 0 ? " on rank " + std::to_string(f.rank) : std::string();
  std::fprintf(stderr, "sweep: %s %s in %.1f s%s (%zu/%zu)%s%s\n",
               sim::member_name(f.member, static_cast<std::int64_t>(c.plan.members.size())).c_str(),
               status_of_exit(f.exit_code), f.wall, where.c_str(), done, all, f.error.empty() ? "" : ": ",
               f.error.c_str());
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

void short_pause() { std::this_thread::sleep_for(std::chrono::milliseconds(5)); }

}  // namespace shoal::sweep

namespace shoal::app {

CLI::App* add_sweep_command(CLI::App& app) {
  auto opt = std::make_shared<sweep::Options>();
  CLI::App* s = app.add_subcommand("sweep", "run an ensemble of runs: seeds and parameter grids of a plan (TOML)");
  s->add_option("plan", opt->plan, "sweep plan file (TOML; docs/sweeps.md)")->required();
  s->add_option("--out", opt->out, "sweep folder (default: sweeps/<plan name>); run again to resume")
      ->check([](const std::string& v) { return v.empty() ? std::string("must not be empty") : std::string(); });
  s->add_option("--jobs", opt->jobs, "members run at once (per MPI rank; default 1)")->check(CLI::Range(1, 1024));
  s->add_option("--threads", opt->threads, "OpenMP threads per member (default: cores / jobs)")
      ->check(CLI::Range(1, 1024));
  s->add_flag("--quiet", opt->quiet, "no progress lines");
  s->callback([opt] {
    const int code = sweep::sweep_main(*opt);
    std::fflush(stdout);
    std::fflush(stderr);
    std::exit(code);
  });
  return s;
}

}  // namespace shoal::app
