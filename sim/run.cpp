#include "sim/run.hpp"

#include <sys/statvfs.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "kernels/unicycle.hpp"
#include "shoal/version.hpp"
#include "sim/checkpoint.hpp"
#include "sim/output.hpp"
#include "sim/scene_schema.hpp"
#include "sim/simulation.hpp"
#include "sim/trajectory_writer.hpp"

namespace shoal::sim {
namespace {

constexpr std::string_view kPredatorHeader = "step,t,x,y,theta,xd,yd";

void write_predator(CsvWriter& w, const Simulation& sim) {
  const PredatorState& q = sim.state().predator;
  w << sim.step_index() << sim.time() << q.x << q.y << q.theta << q.xd << q.yd;
  w.end_row();
}

void write_metrics(CsvWriter& w, const StepMetrics& m) {
  w << m.step << m.t << m.centroid_food_dist << m.reach_fraction << m.min_pair_dist << m.close_pairs
    << m.spacing_error << m.components << m.polarization << m.forage << m.evade << m.captured
    << m.min_predator_dist << m.captures << m.rms_zx << m.rms_zy << m.rms_ztheta;
  w.end_row();
}

nlohmann::ordered_json resolved_parameters(const Scene& scene) {
  SceneParams p = scene.params;
  nlohmann::ordered_json j;
  for (const KeySpec& k : scene_keys()) {
    FieldRef f = k.field(p);
    std::visit([&](auto* v) { j[std::string(k.key)] = *v; }, f);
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

// Times of the agent error samples of single-agent scenes (the t = 10, 20, 40 s).
constexpr double kSampleTimes[] = {10.0, 20.0, 40.0};

volatile std::sig_atomic_t g_stop = 0;

extern "C" void on_stop_signal(int sig) { g_stop = sig; }

// The first non-finite value of the state: lowest agent id, then the first column in
// state_columns order (so the message does not depend on the thread count).
struct NonFinite {
  std::string column;
  std::int64_t agent = -1;  // -1: the predator
  double value = 0;
};

std::optional<NonFinite> find_non_finite(FleetState& s) {
  std::optional<NonFinite> found;
  for (const StateColumn& c : state_columns(s)) {
    const auto* col = std::get_if<Column<double>*>(&c.column);
    if (!col) continue;
    const Column<double>& v = **col;
    const std::size_t limit = found ? static_cast<std::size_t>(found->agent) : v.size();
    for (std::size_t i = 0; i < std::min(limit, v.size()); ++i) {
      if (!std::isfinite(v[i])) {
        found = NonFinite{std::string(c.name), static_cast<std::int64_t>(i), v[i]};
        break;
      }
    }
  }
  if (found) return found;
  const PredatorState& q = s.predator;
  if (q.active) {
    const std::pair<const char*, double> f[] = {{"x", q.x},   {"y", q.y},   {"theta", q.theta}, {"u1", q.u1},
                                                {"u2", q.u2}, {"xd", q.xd}, {"yd", q.yd},       {"thetad", q.thetad}};
    for (const auto& [name, v] : f)
      if (!std::isfinite(v)) return NonFinite{name, -1, v};
  }
  return std::nullopt;
}

std::string number(double v) {
  if (std::isnan(v)) return "nan";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

void check_disk_space(const Scene& scene, const std::filesystem::path& dir) {
  const std::uint64_t need = estimated_trajectory_bytes(scene.params);
  struct statvfs fs {};
  if (need == 0 || ::statvfs(dir.c_str(), &fs) != 0) return;
  const std::uint64_t free = static_cast<std::uint64_t>(fs.f_bavail) * fs.f_frsize;
  if (need > free)
    throw OutputError((dir / trajectory_file_name(scene.params)).string() + ": would need about " +
                      std::to_string(need >> 20) + " MiB, the disk has " + std::to_string(free >> 20) +
                      " MiB free (raise output.every, set output.format = \"hdf5\" or output.agents = false)");
}

}  // namespace

void install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  // SA_RESETHAND: a second Ctrl-C kills at once; SA_RESTART: writes in progress are not cut short.
  sa.sa_flags = SA_RESTART | SA_RESETHAND;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::signal(SIGXFSZ, SIG_IGN);
}

int stop_signal() { return g_stop; }

void request_stop(int signal) { g_stop = signal; }

RunResult run_scene(const Scene& scene, const RunOptions& options, const std::vector<RunObserver*>& observers,
                    const ProgressFn& progress) {
  const SceneParams& p = scene.params;
  const std::int64_t n = scene.agent_count();
  const Checkpoint* resume = options.resume;
  const std::filesystem::path checkpoint_path = options.out_dir / kCheckpointName;
  if (!resume) {
    if (p.output.agents && p.output.format == "csv" && n > p.output.agents_max) {
      throw SceneError(scene.path.string() + ": output.agents: the fleet has " + std::to_string(n) +
                       " agents, more than output.agents_max = " + std::to_string(p.output.agents_max) +
                       "; set output.format = \"hdf5\", output.agents = false or raise output.agents_max");
    }
    if (!options.dir_prepared) prepare_output_dir(options.out_dir, options.force);
    check_disk_space(scene, options.out_dir);
  }
  const double wall_before = resume ? resume->progress.wall_seconds : 0.0;
  const auto wall0 = std::chrono::steady_clock::now();
  auto wall = [&] {
    return wall_before + std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  };

  Simulation sim(scene);
  RunProgress acc;
  acc.min_pair_dist = std::numeric_limits<double>::infinity();
  acc.min_predator_dist = std::numeric_limits<double>::infinity();
  acc.samples.resize(std::size(kSampleTimes));
  std::unique_ptr<TrajectoryWriter> agents;
  std::optional<CsvWriter> predator;
  std::optional<CsvWriter> metrics;
  const std::string agents_name = trajectory_file_name(p);
  const auto state_n = static_cast<std::size_t>(n);
  if (resume) {
    restore_simulation(sim, *resume, checkpoint_path);
    acc = resume->progress;
    if (acc.samples.size() != std::size(kSampleTimes))
      throw CheckpointError(checkpoint_path.string() + ": not a usable checkpoint: wrong number of error samples");
    if (p.output.agents)
      agents = make_trajectory_writer(p, state_n, options.out_dir, resume->output(checkpoint_path, agents_name));
    if (sim.state().predator.active)
      predator.emplace(options.out_dir / "predator.csv", resume->output(checkpoint_path, "predator.csv"));
    metrics.emplace(options.out_dir / "metrics.csv", resume->output(checkpoint_path, "metrics.csv"));
  } else {
    if (p.output.agents) agents = make_trajectory_writer(p, state_n, options.out_dir, std::nullopt);
    if (sim.state().predator.active) predator.emplace(options.out_dir / "predator.csv", kPredatorHeader);
    metrics.emplace(options.out_dir / "metrics.csv", kMetricsHeader);
  }

  // Writes a checkpoint of the state after the last completed step; the outputs are handed to
  // the OS first so that the lengths it records are on disk.
  bool checkpointed = resume != nullptr;
  auto checkpoint = [&] {
    acc.outputs.clear();
    if (agents) {
      agents->sync();
      acc.outputs.emplace_back(agents->name(), agents->position());
    }
    if (predator) {
      predator->sync();
      acc.outputs.emplace_back("predator.csv", predator->size());
    }
    metrics->sync();
    acc.outputs.emplace_back("metrics.csv", metrics->size());
    acc.wall_seconds = wall();
    const std::string& cmd = resume ? resume->command_line : options.command_line;
    write_checkpoint(checkpoint_path, sim, acc, cmd);
    if (!checkpointed) {
      // From now on a failure leaves the .partial files for a resume from this checkpoint.
      if (agents) agents->keep_partial_on_discard();
      if (predator) predator->keep_partial_on_discard();
      metrics->keep_partial_on_discard();
      checkpointed = true;
    }
  };

  const std::int64_t substeps = p.scene.substeps;
  const std::int64_t frame_every = substeps / p.video.frames_per_step;
  const double h = scene.h();

  auto record = [&](const Simulation& s) {
    const std::int64_t k = s.substep_index();
    if (agents && k % p.output.every == 0) agents->write(s);
    if (predator && k % p.output.every == 0) write_predator(*predator, s);
    if (!observers.empty() && k % frame_every == 0) {
      const FrameView f = s.frame();
      for (RunObserver* o : observers) o->on_frame(f);
    }
    if (!p.navigation.enabled) {
      for (std::size_t j = 0; j < std::size(kSampleTimes); ++j) {
        std::vector<kernels::TrackingError>& e = acc.samples[j];
        if (e.empty() && std::fabs(s.time() - kSampleTimes[j]) < 0.5 * h) {
          const FleetState& st = s.state();
          for (std::size_t i = 0; i < st.n; ++i)
            e.push_back(kernels::tracking_error({st.x[i], st.y[i], st.theta[i]}, st.xd[i], st.yd[i], st.thetad[i]));
        }
      }
    }
  };

  RunResult r;
  const std::int64_t steps = scene.steps();
  r.total_steps = steps;
  if (!resume) {
    record(sim);
  } else if (!observers.empty()) {
    // A new video segment starts at the resumed instant (the CSVs already hold this row).
    const FrameView f = sim.frame();
    for (RunObserver* o : observers) o->on_frame(f);
  }
  // Only watch the substeps when something is recorded between navigation-step boundaries:
  // without a hook the simulation may run every substep of an agent at once (the fused kernel),
  // and what falls on a boundary is recorded after the step.
  const bool rows_between = (agents || predator) && p.output.every % substeps != 0;
  const bool frames_between = !observers.empty() && frame_every != substeps;
  const bool watch = rows_between || frames_between || !p.navigation.enabled;
  const Simulation::SubstepHook hook = watch ? Simulation::SubstepHook(record) : Simulation::SubstepHook();
  const std::int64_t first = sim.step_index();
  for (std::int64_t i = first; i < steps; ++i) {
    if (g_stop != 0) {
      r.status = RunStatus::kInterrupted;
      r.signal = g_stop;
      break;
    }
    // Where every output stands at this step boundary: a failing step is cut back to here.
    const std::uint64_t agents_mark = agents ? agents->position() : 0;
    const std::uint64_t predator_mark = predator ? predator->size() : 0;
    try {
      sim.step(hook);
      if (!watch) record(sim);
      if (auto bad = find_non_finite(const_cast<FleetState&>(sim.state()))) {
        throw SimulationError("non-finite value in the state at navigation step " + std::to_string(i + 1) +
                              " (t = " + number(sim.time()) + " s): " +
                              (bad->agent >= 0 ? "agent " + std::to_string(bad->agent) : std::string("the predator")) +
                              ", column " + bad->column + " = " + number(bad->value));
      }
    } catch (const SimulationError& e) {
      std::string msg = e.what();
      // A kernel's flag names the phase and agent; the guard adds the column where one is non-finite.
      if (msg.rfind("non-finite value in the state", 0) != 0) {
        if (auto bad = find_non_finite(const_cast<FleetState&>(sim.state())))
          msg += " (column " + bad->column + " of " +
                 (bad->agent >= 0 ? "agent " + std::to_string(bad->agent) : std::string("the predator")) + " = " +
                 number(bad->value) + ")";
      }
      if (agents) agents->truncate(agents_mark);
      if (predator) predator->truncate(predator_mark);
      r.status = RunStatus::kFailed;
      r.steps = i;
      r.error = msg + "; outputs kept up to navigation step " + std::to_string(i);
      break;
    }
    const StepMetrics m = compute_metrics(sim);
    write_metrics(*metrics, m);
    if (!std::isnan(m.min_pair_dist)) acc.min_pair_dist = std::min(acc.min_pair_dist, m.min_pair_dist);
    if (!std::isnan(m.min_predator_dist)) acc.min_predator_dist = std::min(acc.min_predator_dist, m.min_predator_dist);
    acc.max_components = std::max(acc.max_components, m.components);
    if (acc.reach_time < 0 && m.reach_fraction >= 0.9) acc.reach_time = m.t;
    acc.last = m;
    if (progress) progress(i + 1, steps, wall());
    if (options.checkpoint_every > 0 && (i + 1) % options.checkpoint_every == 0 && i + 1 < steps) checkpoint();
  }
  if (r.status != RunStatus::kFailed) r.steps = sim.step_index();
  if (r.status == RunStatus::kInterrupted) checkpoint();
  r.min_pair_dist = std::isfinite(acc.min_pair_dist) ? acc.min_pair_dist : std::numeric_limits<double>::quiet_NaN();
  r.min_predator_dist =
      std::isfinite(acc.min_predator_dist) ? acc.min_predator_dist : std::numeric_limits<double>::quiet_NaN();
  r.max_components = acc.max_components;
  r.reach_time = acc.reach_time;
  r.last = acc.last;

  for (std::size_t j = 0; j < std::size(kSampleTimes); ++j) {
    const std::vector<kernels::TrackingError>& e = acc.samples[j];
    for (std::size_t i = 0; i < e.size() && i < 8; ++i) {
      char line[160];
      std::snprintf(line, sizeof line, "agent %zu at t = %4.0f s: |zx| = %.3e m, |zy| = %.3e m, |ztheta| = %.3e rad", i,
                    kSampleTimes[j], std::fabs(e[i].zx), std::fabs(e[i].zy), std::fabs(e[i].ztheta));
      r.notes.emplace_back(line);
    }
  }

  if (agents) agents->commit();
  if (predator) predator->commit();
  metrics->commit();
  for (RunObserver* o : observers) o->finish();
  r.wall_seconds = wall();
  if (r.status == RunStatus::kComplete) {
    std::error_code ec;
    std::filesystem::remove(checkpoint_path, ec);
  }

  nlohmann::ordered_json j;
  j["shoal_version"] = kVersion;
  j["git_revision"] = kGitRevision;
  j["scene_path"] = scene.path.string();
  j["scene_sha256"] = scene.sha256;
  j["command_line"] = resume ? resume->command_line : options.command_line;
  if (resume) {
    j["resumed_from_step"] = first;
    j["resume_command_line"] = options.command_line;
  }
  j["seed"] = p.scene.seed;
  j["threads"] = options.threads;
  j["agents"] = n;
  j["steps"] = steps;
  j["steps_completed"] = r.steps;
  j["simulated_seconds"] = r.status == RunStatus::kFailed ? static_cast<double>(r.steps) * p.scene.dt : sim.time();
  j["wall_seconds"] = r.wall_seconds;
  switch (r.status) {
    case RunStatus::kComplete: j["status"] = "complete"; break;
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
  nlohmann::ordered_json outs = nlohmann::ordered_json::array();
  if (agents) outs.push_back(agents->name());
  if (agents && agents->name() == "agents.h5") outs.push_back("agents.xmf");  // its XDMF sidecar (issue 13)
  outs.push_back("metrics.csv");
  if (predator) outs.push_back("predator.csv");
  j["outputs"] = outs;
  j["parameters"] = resolved_parameters(scene);
  write_file_atomic(options.out_dir / "run.json", j.dump(2) + "\n");
  return r;
}

std::vector<std::string> summary_lines(const Scene& scene, const RunResult& r) {
  std::vector<std::string> out;
  char line[256];
  const StepMetrics& m = r.last;
  std::snprintf(line, sizeof line, "%s: %lld agents, %lld steps (%.1f s simulated) in %.2f s wall",
                scene.params.scene.name.c_str(), static_cast<long long>(scene.agent_count()),
                static_cast<long long>(r.steps), m.t, r.wall_seconds);
  out.emplace_back(line);
  if (scene.params.navigation.enabled) {
    char reached[32] = "never";
    if (r.reach_time >= 0) std::snprintf(reached, sizeof reached, "t = %.1f s", r.reach_time);
    std::snprintf(line, sizeof line,
                  "food: centroid %.2f m away, %.1f%% of agents within %.0f m, 90%% reached at %s",
                  m.centroid_food_dist, 100.0 * m.reach_fraction, scene.params.food.reach_radius, reached);
    out.emplace_back(line);
    std::snprintf(line, sizeof line,
                  "fleet: min separation %.3f m over the run, %lld pairs closer than %.2f m now, components %lld "
                  "(max %lld), polarisation %.3f",
                  r.min_pair_dist, static_cast<long long>(m.close_pairs), scene.params.metrics.safety_distance,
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
  for (const std::string& n : r.notes) out.push_back(n);
  return out;
}

}  // namespace shoal::sim
