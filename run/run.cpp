// The run loop: a Run holds the simulation, its outputs and observers and the step clock, and
// serves each event the clock says is due (rows, frames, samples, metrics, checkpoints) until the
// end, a stop request or a failing step; then commits and records the run (run.json).
#include "run/run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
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
#include "run/signals.hpp"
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

std::string number(double v) {
  if (std::isnan(v)) return "nan";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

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
  j["command_line"] = o.resume ? o.resume->checkpoint->command_line : o.command_line;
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
        run_id_(o.resume ? o.resume->checkpoint->progress.run_id : new_run_id()),
        sim_(scene),
        outputs_(prepare(scene, o, sim_, run_id_)),
        totals_(o.resume ? o.resume->checkpoint->progress : RunTotals{}),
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
    totals_.run_id = r_.run_id = run_id_;  // kept by every resume (docs/robustness.md, "Checkpoint and resume")
    set_stop_record_run_id(run_id_);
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
    if (const int sig = stop_signal(); sig != 0) {
      r_.status = RunStatus::kInterrupted;
      r_.signal = sig;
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
      restore_simulation(sim, *o.resume->checkpoint, o.out_dir / kCheckpointName);
    else
      check_disk_space(scene, o.out_dir);
    return RunOutputs(scene, o.out_dir, o.resume, run_id, sim.backend());
  }
  RunTiming& time_() { return r_.timing; }

  // Serves the row, frame, sample and metrics events due at the current substep.
  void serve(std::uint32_t due) {
    if (due & kEventRow) watch_.time(time_().writing, [&] { outputs_.write_rows(sim_.step_index(), sim_.time()); });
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
      write_checkpoint(checkpoint_path_, sim_, totals_,
                       o_.resume ? o_.resume->checkpoint->command_line : o_.command_line);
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
  Simulation sim_;  // before outputs_: its backend, which the rows are snapshots of, outlives them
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

}  // namespace shoal::sim
