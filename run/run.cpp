#include "run/run.hpp"

#include <fcntl.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <type_traits>

#include "core/output.hpp"
#include "io/checkpoint.hpp"
#include "io/trajectory_writer.hpp"
#include "kernels/unicycle.hpp"
#include "run/run_folder.hpp"
#include "run/run_outputs.hpp"
#include "scene/scene_schema.hpp"
#include "shoal/version.hpp"
#include "sim/memory_estimate.hpp"
#include "sim/simulation.hpp"
#include "sim/step_clock.hpp"

namespace shoal::sim {

namespace fs = std::filesystem;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

nlohmann::ordered_json resolved_parameters(const Scene& scene) {
  SceneParams p = scene.params;
  nlohmann::ordered_json j;
  for (const KeySpec& k : scene_keys()) {
    FieldRef f = k.field(p);
    std::visit(
        [&](auto v) {
          if constexpr (std::is_same_v<decltype(v), ChoiceRef>)
            j[std::string(k.key)] = std::string(choice_name(k.key, *v.index));
          else
            j[std::string(k.key)] = *v;
        },
        f);
  }
  nlohmann::ordered_json agents = nlohmann::ordered_json::array();
  for (const AgentInit& a : p.agents) {
    nlohmann::ordered_json e;
    for (const AgentKeySpec& k : agent_keys()) e[std::string(k.key)] = a.*(k.field);
    agents.push_back(e);
  }
  j["agents"] = agents;
  return j;
}

volatile std::sig_atomic_t g_stop = 0;
volatile std::sig_atomic_t g_signals = 0;  // stop signals received so far
// Where an aborted stop records itself (set before the run; read by the handler only).
char g_record_dir[4096] = {};
// The run's id, for the aborted record (set when the run starts).
char g_run_id[40] = {};
// Seconds an orderly stop may take before it is aborted (SHOAL_STOP_TIMEOUT overrides).
unsigned g_stop_seconds = 300;

// Async-signal-safe: writes `s` to fd.
void put(int fd, const char* s) {
  std::size_t n = 0;
  while (s[n] != '\0') ++n;
  while (n > 0) {
    const ssize_t w = ::write(fd, s, n);
    if (w <= 0) return;
    s += w;
    n -= static_cast<std::size_t>(w);
  }
}

// The orderly stop is abandoned (a third signal, or it took too long): record that in run.json
// with async-signal-safe calls only (open, write, rename), say so on stderr, and exit at once.
[[noreturn]] void abort_stop(bool timed_out) {
  const int first = g_stop != 0 ? static_cast<int>(g_stop) : SIGTERM;
  const char* sig = first == SIGINT ? "SIGINT" : "SIGTERM";
  const char* why = timed_out ? "the orderly stop took too long" : "a third signal during the orderly stop";
  if (g_record_dir[0] != '\0') {
    char tmp[4200], fin[4200];
    std::size_t n = 0;
    while (g_record_dir[n] != '\0' && n < 4096) ++n;
    for (std::size_t i = 0; i < n; ++i) tmp[i] = fin[i] = g_record_dir[i];
    const char* t = "/run.json.aborted.partial";
    const char* f = "/run.json";
    std::size_t i = 0;
    for (; t[i] != '\0'; ++i) tmp[n + i] = t[i];
    tmp[n + i] = '\0';
    for (i = 0; f[i] != '\0'; ++i) fin[n + i] = f[i];
    fin[n + i] = '\0';
    const int fd = ::open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (fd >= 0) {
      put(fd, "{\n  \"status\": \"aborted\",\n  \"signal\": \"");
      put(fd, sig);
      put(fd, "\",\n  \"run_id\": \"");
      put(fd, g_run_id);
      put(fd, "\",\n  \"abort_reason\": \"");
      put(fd, why);
      put(fd,
          "\",\n  \"note\": \"outputs not completed are left under their .partial names; checkpoint.bin, "
          "if present, is the last one written before the stop\"\n}\n");
      ::fsync(fd);
      ::close(fd);
      ::rename(tmp, fin);
    }
  }
  put(2, "shoal: error: stop aborted (");
  put(2, why);
  put(2, "); run.json records it\n");
  ::_exit(128 + first);
}

extern "C" void on_stop_signal(int sig) {
  const int n = g_signals + 1;
  g_signals = n;
  if (n == 1) {
    g_stop = sig;
    ::alarm(g_stop_seconds);  // a stop that hangs is aborted, and recorded
    // Said after the alarm is armed: whoever reads this line knows the stop timer runs.
    put(2, sig == SIGINT ? "shoal: SIGINT" : "shoal: SIGTERM");
    put(2, " received: stopping at the next step boundary (a third signal aborts)\n");
    return;
  }
  if (n == 2) return;  // absorbed: GNU timeout, systemd and impatient users send a second one
  abort_stop(false);
}

extern "C" void on_stop_timeout(int) {
  if (g_signals > 0) abort_stop(true);
}

std::string number(double v) {
  if (std::isnan(v)) return "nan";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

void check_disk_space(const Scene& scene, const std::filesystem::path& dir) {
  // Every output, not only the trajectory (issue 15, class 10).
  const OutputBytes o = estimated_output_bytes(scene.params);
  const std::uint64_t need = o.total();
  struct statvfs fs {};
  if (need == 0 || ::statvfs(dir.c_str(), &fs) != 0) return;
  const std::uint64_t free = static_cast<std::uint64_t>(fs.f_bavail) * fs.f_frsize;
  if (need > free) {
    auto mib = [](std::uint64_t b) { return std::to_string(b >> 20) + " MiB"; };
    std::string parts =
        scene.params.output.agents ? trajectory_file_name(scene.params) + " " + mib(o.trajectory) + ", " : "";
    parts += "metrics.csv " + mib(o.metrics);
    if (o.predator) parts += ", predator.csv " + mib(o.predator);
    parts += ", checkpoints " + mib(o.checkpoint);
    throw OutputError(dir.string() + ": the outputs would need about " + mib(need) + " (" + parts + "), the disk has " +
                      mib(free) + " free (shorten scene.duration, raise output.every, set output.format = \"hdf5\" " +
                      "or output.agents = false)");
  }
}

}  // namespace

void install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaddset(&sa.sa_mask, SIGINT);  // one handler at a time: the count stays exact
  sigaddset(&sa.sa_mask, SIGTERM);
  // The first SIGINT/SIGTERM asks for an orderly stop, a second is absorbed, a third (or a stop
  // longer than SHOAL_STOP_TIMEOUT seconds, default 300) aborts and records it in run.json (issue
  // 15). SA_RESTART: writes in progress are not cut short.
  sa.sa_flags = SA_RESTART;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  struct sigaction alarm_sa {};
  alarm_sa.sa_handler = on_stop_timeout;
  sigemptyset(&alarm_sa.sa_mask);
  alarm_sa.sa_flags = SA_RESTART;
  sigaction(SIGALRM, &alarm_sa, nullptr);
  if (const char* t = std::getenv("SHOAL_STOP_TIMEOUT"); t != nullptr && *t != '\0') {
    const long v = std::strtol(t, nullptr, 10);
    if (v > 0 && v < 100000) g_stop_seconds = static_cast<unsigned>(v);
  }
  std::signal(SIGXFSZ, SIG_IGN);
}

void set_stop_record_dir(const std::filesystem::path& dir) {
  std::error_code ec;
  const std::string d = std::filesystem::absolute(dir, ec).string();
  if (d.size() < sizeof g_record_dir) {
    std::memcpy(g_record_dir, d.c_str(), d.size() + 1);
  }
}

int stop_signal() { return g_stop; }

void request_stop(int signal) { g_stop = signal; }

namespace {

// A step that produced a non-finite value (the numerical guard found it after the step).
class NonFiniteState : public SimulationError {
 public:
  using SimulationError::SimulationError;
};

std::string where_in_state(const NonFinite& bad) {
  return (bad.agent >= 0 ? "agent " + std::to_string(bad.agent) : std::string("the predator")) + ", column " +
         bad.column + " = " + number(bad.value);
}

// The numerical guard at a step boundary: the first non-finite value stops the run.
void guard(Simulation& sim) {
  if (const auto bad = sim.backend().first_non_finite())
    throw NonFiniteState("non-finite value in the state at navigation step " + std::to_string(sim.step_index()) +
                         " (t = " + number(sim.time()) + " s): " + where_in_state(*bad));
}

// Wall time since the run (or the run it resumes) started, and the time of each part.
class Stopwatch {
 public:
  explicit Stopwatch(double before) : before_(before), t0_(now()) {}
  double wall() const { return before_ + seconds_since(t0_); }
  // Runs f, adding its wall time to `part`.
  template <class F>
  auto time(double& part, F&& f) {
    const auto t = now();
    struct Add {
      double& part;
      std::chrono::steady_clock::time_point t;
      ~Add() { part += seconds_since(t); }
    } add{part, t};
    return f();
  }

 private:
  static std::chrono::steady_clock::time_point now() { return std::chrono::steady_clock::now(); }
  static double seconds_since(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(now() - t).count();
  }
  double before_;
  std::chrono::steady_clock::time_point t0_;
};

// The tracking error of every agent now: a single-agent scene's sample (s6.1 figures).
std::vector<kernels::TrackingError> error_sample(const FleetState& st) {
  std::vector<kernels::TrackingError> e;
  for (std::size_t i = 0; i < st.n; ++i)
    e.push_back(kernels::tracking_error({st.x[i], st.y[i], st.theta[i]}, st.xd[i], st.yd[i], st.thetad[i]));
  return e;
}

std::vector<std::string> sample_notes(const StepClock& clock, const RunTotals& totals) {
  std::vector<std::string> notes;
  for (std::size_t j = 0; j < totals.samples.size(); ++j) {
    const std::vector<kernels::TrackingError>& e = totals.samples[j];
    for (std::size_t i = 0; i < e.size() && i < 8; ++i) {
      char line[160];
      std::snprintf(line, sizeof line, "agent %zu at t = %4.0f s: |zx| = %.3e m, |zy| = %.3e m, |ztheta| = %.3e rad", i,
                    clock.sample_times[j], std::fabs(e[i].zx), std::fabs(e[i].zy), std::fabs(e[i].ztheta));
      notes.emplace_back(line);
    }
  }
  return notes;
}

nlohmann::ordered_json run_record(const Scene& scene, const RunOptions& o, const Simulation& sim, const RunResult& r,
                                  std::int64_t first_step) {
  const SceneParams& p = scene.params;
  nlohmann::ordered_json j;
  j["shoal_version"] = kVersion;
  j["git_revision"] = kGitRevision;
  j["run_id"] = r.run_id;
  j["scene_path"] = scene.path.string();
  j["scene_sha256"] = scene.sha256;
  j["command_line"] = o.resume ? o.resume->command_line : o.command_line;
  if (o.resume) {
    j["resumed_from_step"] = first_step;
    j["resume_command_line"] = o.command_line;
  }
  j["seed"] = p.scene.seed;
  j["backend"] = std::string(sim.backend().name());
  if (const auto device = sim.backend().describe(); !device.empty())
    for (const auto& [key, value] : device) j["backend_device"][key] = value;
  j["threads"] = o.threads;
  j["agents"] = scene.agent_count();
  j["steps"] = r.total_steps;
  j["steps_completed"] = r.steps;
  j["simulated_seconds"] = sim.clock().time(r.steps * sim.clock().substeps);
  j["wall_seconds"] = r.wall_seconds;
  switch (r.status) {
    case RunStatus::kComplete:
      j["status"] = "complete";
      break;
    case RunStatus::kInterrupted:
      j["status"] = "interrupted";
      j["signal"] = r.signal == SIGINT ? "SIGINT" : r.signal == SIGTERM ? "SIGTERM" : std::to_string(r.signal);
      j["checkpoint"] = std::string(kCheckpointName);
      break;
    case RunStatus::kFailed:
      j["status"] = "failed";
      j["error"] = r.error;
      break;
  }
  j["timing"] = {{"simulation", r.timing.simulation}, {"metrics", r.timing.metrics},
                 {"writing", r.timing.writing},       {"writing_in_background", r.timing.writing_in_background},
                 {"rendering", r.timing.rendering},   {"finishing", r.timing.finishing}};
  // What the summary prints: NaN (no pair within R, no predator) and "never" become null.
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(); };
  const StepMetrics& m = r.last;
  j["summary"] = {{"reach_time", r.reach_time >= 0 ? nlohmann::ordered_json(r.reach_time) : nlohmann::ordered_json()},
                  {"final_reach_fraction", num(m.reach_fraction)},
                  {"final_centroid_food_dist", num(m.centroid_food_dist)},
                  {"min_pair_dist", num(r.min_pair_dist)},
                  {"max_components", r.max_components},
                  {"min_predator_dist", num(r.min_predator_dist)},
                  {"captures", m.captures},
                  {"final_evade", m.evade},
                  {"final_rms_zx", num(m.rms_zx)},
                  {"final_rms_zy", num(m.rms_zy)},
                  {"final_rms_ztheta", num(m.rms_ztheta)}};
  j["parameters"] = resolved_parameters(scene);
  return j;
}

// One run in progress: the simulation, its outputs and observers, the totals, and the clock
// that says what is due when. run_scene below drives it; each member serves one kind of event.
class Run {
 public:
  Run(const Scene& scene, const RunOptions& o, const std::vector<RunObserver*>& observers)
      : scene_(scene),
        o_(o),
        observers_(observers),
        checkpoint_path_(o.out_dir / kCheckpointName),
        run_id_(o.resume ? o.resume->progress.run_id : new_run_id()),
        sim_(scene),
        outputs_(prepare(scene, o, sim_, run_id_)),
        totals_(o.resume ? o.resume->progress : RunTotals{}),
        clock_(StepClock::of(scene, {.rows = outputs_.writes_rows(),
                                     .frames = wants_frames(observers),
                                     .samples = !scene.params.navigation.enabled,
                                     .checkpoint_every = o.checkpoint_every})),
        watch_(totals_.wall_seconds),
        first_step_(sim_.step_index()) {
    if (!o.resume) totals_.samples.resize(clock_.sample_at.size());
    if (totals_.samples.size() != clock_.sample_at.size())
      throw CheckpointError(checkpoint_path_.string() + ": not a usable checkpoint: wrong number of error samples");
    r_.total_steps = clock_.steps;
    totals_.run_id = r_.run_id = run_id_;  // kept by every resume (issue 15, class 1)
    std::snprintf(g_run_id, sizeof g_run_id, "%s", run_id_.c_str());
    mark_ = outputs_.mark();
  }

  bool done() const { return sim_.substep_index() >= clock_.total; }

  // The first instant: every row and the metrics at t = 0. A resumed run's files already hold
  // this instant, and so does the video segment before the stop (the new one starts after it).
  void serve_first_instant() {
    if (!o_.resume) serve(clock_.due(0));
  }

  // At a navigation-step boundary: a stop request ends the loop; otherwise remember where every
  // output stands (a failing step is cut back to here).
  bool stop_requested() {
    if (!clock_.at_step_start(sim_.substep_index())) return false;
    if (g_stop != 0) {
      r_.status = RunStatus::kInterrupted;
      r_.signal = g_stop;
      return true;
    }
    mark_ = outputs_.mark();
    return false;
  }

  // Advances to the next substep with something due and serves it; false when the step failed.
  bool advance_to_next_event() {
    const std::int64_t next = clock_.next(sim_.substep_index());
    const std::uint32_t due = clock_.due(next);
    try {
      watch_.time(time_().simulation, [&] { sim_.advance(next - sim_.substep_index()); });
      if (due & kEventStepEnd) guard(sim_);
    } catch (const SimulationError& e) {
      fail(e, (next - 1) / clock_.substeps);
      return false;
    }
    serve(due);
    if ((due & kEventStepEnd) && progress_) progress_(sim_.step_index(), clock_.steps, watch_.wall());
    if (due & kEventCheckpoint) checkpoint();
    return true;
  }

  // Ends the run: checkpoint if interrupted, commit the outputs, let observers finish, record it.
  RunResult finish() {
    if (r_.status != RunStatus::kFailed) r_.steps = sim_.step_index();
    if (r_.status == RunStatus::kInterrupted) checkpoint();
    r_.min_pair_dist = std::isfinite(totals_.min_pair_dist) ? totals_.min_pair_dist : kNaN;
    r_.min_predator_dist = std::isfinite(totals_.min_predator_dist) ? totals_.min_predator_dist : kNaN;
    r_.max_components = totals_.max_components;
    r_.reach_time = totals_.reach_time;
    r_.last = totals_.last;
    r_.notes = sample_notes(clock_, totals_);
    r_.files = o_.earlier_files;
    for (OutputFile& f : watch_.time(time_().writing, [&] { return outputs_.commit(); }))
      r_.files.push_back(std::move(f));
    time_().writing_in_background = outputs_.background_seconds();
    watch_.time(time_().finishing, [&] {
      for (RunObserver* x : observers_)
        for (OutputFile& f : x->finish(r_.status)) r_.files.push_back(std::move(f));
    });
    std::error_code ec;
    if (r_.status == RunStatus::kComplete) {
      fs::remove(checkpoint_path_, ec);
      fs::remove(partial_name(checkpoint_path_), ec);  // a hard kill mid-checkpoint leaves one
    }
    if (r_.status == RunStatus::kInterrupted) r_.files.push_back({checkpoint_path_, "checkpoint"});
    r_.wall_seconds = watch_.wall();
    watch_.time(time_().writing,
                [&] { write_run_record(o_.out_dir, run_record(scene_, o_, sim_, r_, first_step_), r_.files); });
    return r_;
  }

  void set_progress(const ProgressFn& f) { progress_ = f; }

 private:
  static bool wants_frames(const std::vector<RunObserver*>& obs) {
    return std::any_of(obs.begin(), obs.end(), [](RunObserver* x) { return x->wants_frames(); });
  }
  // Before the outputs open: the disk check (a new run), or the checkpoint's state (a resume).
  static RunOutputs prepare(const Scene& scene, const RunOptions& o, Simulation& sim, const std::string& run_id) {
    if (o.resume)
      restore_simulation(sim, *o.resume, o.out_dir / kCheckpointName);
    else
      check_disk_space(scene, o.out_dir);
    return RunOutputs(scene, o.out_dir, o.resume, run_id, o.verified);
  }
  RunTiming& time_() { return r_.timing; }

  // Serves the row, frame, sample and metrics events due at the current substep.
  void serve(std::uint32_t due) {
    if (due & kEventRow) watch_.time(time_().writing, [&] { outputs_.write_rows(sim_); });
    if (due & kEventFrame)
      watch_.time(time_().rendering, [&] {
        // Poses straight from the device when every observer of frames can draw from there.
        bool device = true;
        for (RunObserver* x : observers_)
          if (x->wants_frames()) device = device && x->draws_from_device();
        const FrameView f = device ? sim_.device_frame() : sim_.frame();
        for (RunObserver* x : observers_)
          if (x->wants_frames()) x->on_frame(f);
      });
    if (due & kEventSample) {
      const auto at = std::find(clock_.sample_at.begin(), clock_.sample_at.end(), sim_.substep_index());
      totals_.samples[static_cast<std::size_t>(at - clock_.sample_at.begin())] = error_sample(sim_.state());
    }
    if (due & kEventMetrics) {
      const StepMetrics m = watch_.time(time_().metrics, [&] { return sim_.metrics(); });
      watch_.time(time_().writing, [&] { outputs_.write_metrics(m); });
      totals_.add(m);
    }
  }

  void checkpoint() {
    watch_.time(time_().writing, [&] {
      totals_.outputs = outputs_.sync_for_checkpoint();
      totals_.wall_seconds = watch_.wall();
      write_checkpoint(checkpoint_path_, sim_, totals_, o_.resume ? o_.resume->command_line : o_.command_line);
    });
  }

  // A step failed after `steps_done` complete steps: the outputs go back to the step before.
  void fail(const SimulationError& e, std::int64_t steps_done) {
    std::string msg = e.what();
    // A kernel's flag names the phase and agent; the guard adds where the state is non-finite.
    if (!dynamic_cast<const NonFiniteState*>(&e))
      if (const auto bad = sim_.backend().first_non_finite())
        msg += " (column " + bad->column + " of " +
               (bad->agent >= 0 ? "agent " + std::to_string(bad->agent) : std::string("the predator")) + " = " +
               number(bad->value) + ")";
    outputs_.cut_back(mark_);
    r_.status = RunStatus::kFailed;
    r_.steps = steps_done;
    r_.error = msg + "; outputs kept up to navigation step " + std::to_string(steps_done);
  }

  const Scene& scene_;
  const RunOptions& o_;
  const std::vector<RunObserver*>& observers_;
  fs::path checkpoint_path_;
  std::string run_id_;
  Simulation sim_;
  RunOutputs outputs_;
  RunTotals totals_;
  StepClock clock_;
  Stopwatch watch_;
  std::int64_t first_step_;
  RunOutputs::Mark mark_;
  ProgressFn progress_;
  RunResult r_;
};

}  // namespace

RunResult run_scene(const Scene& scene, const RunOptions& options, const std::vector<RunObserver*>& observers,
                    const ProgressFn& progress) {
  Run run(scene, options, observers);
  run.set_progress(progress);
  run.serve_first_instant();
  while (!run.done()) {
    if (run.stop_requested()) break;          // a signal, seen at a step boundary
    if (!run.advance_to_next_event()) break;  // a failing step
  }
  return run.finish();
}

std::vector<std::string> summary_lines(const Scene& scene, const RunResult& r) {
  std::vector<std::string> out;
  char line[256];
  const StepMetrics& m = r.last;
  const auto count = [](long long n, const char* one, const char* many) {
    return std::to_string(n) + " " + (n == 1 ? one : many);
  };
  std::snprintf(line, sizeof line, "%s: %s, %s (%.1f s simulated) in %.2f s wall", scene.params.scene.name.c_str(),
                count(scene.agent_count(), "agent", "agents").c_str(), count(r.steps, "step", "steps").c_str(), m.t,
                r.wall_seconds);
  out.emplace_back(line);
  if (scene.params.navigation.enabled) {
    char reached[48] = "90% of the fleet never reached it";
    if (r.reach_time >= 0)
      std::snprintf(reached, sizeof reached, "90%% of the fleet there at t = %.1f s", r.reach_time);
    std::snprintf(line, sizeof line, "food: centroid %.2f m away, %.1f%% of agents within %.0f m, %s",
                  m.centroid_food_dist, 100.0 * m.reach_fraction, scene.params.food.reach_radius, reached);
    out.emplace_back(line);
    char separation[64];
    if (std::isnan(r.min_pair_dist))
      std::snprintf(separation, sizeof separation, "no two agents within %.0f m", scene.params.navigation.range);
    else
      std::snprintf(separation, sizeof separation, "min separation %.3f m", r.min_pair_dist);
    std::snprintf(line, sizeof line,
                  "fleet: %s over the run, %lld pairs closer than %.2f m now, components %lld (max %lld), "
                  "polarisation %.3f",
                  separation, static_cast<long long>(m.close_pairs), scene.params.metrics.safety_distance,
                  static_cast<long long>(m.components), static_cast<long long>(r.max_components), m.polarization);
    out.emplace_back(line);
    if (scene.params.predator.enabled) {
      std::snprintf(line, sizeof line, "predator: closest approach %.3f m, captures %lld, %lld evading now",
                    r.min_predator_dist, static_cast<long long>(m.captures), static_cast<long long>(m.evade));
      out.emplace_back(line);
    }
  }
  std::snprintf(line, sizeof line, "tracking: rms zx %.3e m, zy %.3e m, ztheta %.3e rad", m.rms_zx, m.rms_zy,
                m.rms_ztheta);
  out.emplace_back(line);
  if (scene.params.metrics.every > 1)
    out.emplace_back("metrics every " + std::to_string(scene.params.metrics.every) +
                     " navigation steps (and the last): the figures above are over those steps");
  for (const std::string& n : r.notes) out.push_back(n);
  return out;
}

}  // namespace shoal::sim
