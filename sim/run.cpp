#include "sim/run.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "kernels/unicycle.hpp"
#include "shoal/version.hpp"
#include "sim/output.hpp"
#include "sim/scene_schema.hpp"
#include "sim/simulation.hpp"

namespace shoal::sim {
namespace {

constexpr std::string_view kAgentsHeader =
    "step,t,id,x,y,theta,u1,u2,xd,yd,thetad,vd,wd,zx,zy,ztheta,mode";
constexpr std::string_view kPredatorHeader = "step,t,x,y,theta,xd,yd";

void write_agents(CsvWriter& w, const Simulation& sim) {
  const FleetState& s = sim.state();
  const double t = sim.time();
  for (std::size_t i = 0; i < s.n; ++i) {
    const kernels::TrackingError e = kernels::tracking_error({s.x[i], s.y[i], s.theta[i]}, s.xd[i], s.yd[i], s.thetad[i]);
    w << sim.step_index() << t << static_cast<std::int64_t>(i) << s.x[i] << s.y[i] << s.theta[i] << s.u1[i] << s.u2[i]
      << s.xd[i] << s.yd[i] << s.thetad[i] << s.vd[i] << s.wd[i] << e.zx << e.zy << e.ztheta
      << static_cast<std::int64_t>(s.mode[i]);
    w.end_row();
  }
}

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

// Samples of agent errors at fixed times for single-agent scenes (the t = 10, 20, 40 s).
struct ErrorSample {
  double t;
  std::vector<kernels::TrackingError> e;
};

}  // namespace

RunResult run_scene(const Scene& scene, const RunOptions& options, const std::vector<RunObserver*>& observers,
                    const ProgressFn& progress) {
  const SceneParams& p = scene.params;
  const std::int64_t n = scene.agent_count();
  if (p.output.agents && n > p.output.agents_max) {
    throw SceneError(scene.path.string() + ": output.agents: the fleet has " + std::to_string(n) +
                     " agents, more than output.agents_max = " + std::to_string(p.output.agents_max) +
                     "; set output.agents = false or raise output.agents_max");
  }
  if (!options.dir_prepared) prepare_output_dir(options.out_dir, options.force);
  const auto wall0 = std::chrono::steady_clock::now();
  auto wall = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count(); };

  Simulation sim(scene);
  std::optional<CsvWriter> agents, predator;
  if (p.output.agents) agents.emplace(options.out_dir / "agents.csv", kAgentsHeader);
  if (sim.state().predator.active) predator.emplace(options.out_dir / "predator.csv", kPredatorHeader);
  CsvWriter metrics(options.out_dir / "metrics.csv", kMetricsHeader);

  const std::int64_t substeps = p.scene.substeps;
  const std::int64_t frame_every = substeps / p.video.frames_per_step;
  std::vector<ErrorSample> samples;
  for (double t : {10.0, 20.0, 40.0}) samples.push_back({t, {}});
  const double h = scene.h();

  auto record = [&](const Simulation& s) {
    const std::int64_t k = s.substep_index();
    if (agents && k % p.output.every == 0) write_agents(*agents, s);
    if (predator && k % p.output.every == 0) write_predator(*predator, s);
    if (!observers.empty() && k % frame_every == 0) {
      const FrameView f = s.frame();
      for (RunObserver* o : observers) o->on_frame(f);
    }
    if (!p.navigation.enabled) {
      for (ErrorSample& e : samples) {
        if (e.e.empty() && std::fabs(s.time() - e.t) < 0.5 * h) {
          const FleetState& st = s.state();
          for (std::size_t i = 0; i < st.n; ++i)
            e.e.push_back(kernels::tracking_error({st.x[i], st.y[i], st.theta[i]}, st.xd[i], st.yd[i], st.thetad[i]));
        }
      }
    }
  };

  RunResult r;
  r.min_pair_dist = std::numeric_limits<double>::infinity();
  r.min_predator_dist = std::numeric_limits<double>::infinity();
  record(sim);
  const std::int64_t steps = scene.steps();
  for (std::int64_t i = 0; i < steps; ++i) {
    sim.step(record);
    const StepMetrics m = compute_metrics(sim);
    write_metrics(metrics, m);
    if (!std::isnan(m.min_pair_dist)) r.min_pair_dist = std::min(r.min_pair_dist, m.min_pair_dist);
    if (!std::isnan(m.min_predator_dist)) r.min_predator_dist = std::min(r.min_predator_dist, m.min_predator_dist);
    r.max_components = std::max(r.max_components, m.components);
    if (r.reach_time < 0 && m.reach_fraction >= 0.9) r.reach_time = m.t;
    r.last = m;
    if (progress) progress(i + 1, steps, wall());
  }
  r.steps = steps;
  if (!std::isfinite(r.min_pair_dist)) r.min_pair_dist = std::numeric_limits<double>::quiet_NaN();
  if (!std::isfinite(r.min_predator_dist)) r.min_predator_dist = std::numeric_limits<double>::quiet_NaN();

  for (const ErrorSample& e : samples) {
    for (std::size_t i = 0; i < e.e.size() && i < 8; ++i) {
      char line[160];
      std::snprintf(line, sizeof line, "agent %zu at t = %4.0f s: |zx| = %.3e m, |zy| = %.3e m, |ztheta| = %.3e rad", i,
                    e.t, std::fabs(e.e[i].zx), std::fabs(e.e[i].zy), std::fabs(e.e[i].ztheta));
      r.notes.emplace_back(line);
    }
  }

  if (agents) agents->commit();
  if (predator) predator->commit();
  metrics.commit();
  for (RunObserver* o : observers) o->finish();
  r.wall_seconds = wall();

  nlohmann::ordered_json j;
  j["shoal_version"] = kVersion;
  j["git_revision"] = kGitRevision;
  j["scene_path"] = scene.path.string();
  j["scene_sha256"] = scene.sha256;
  j["command_line"] = options.command_line;
  j["seed"] = p.scene.seed;
  j["threads"] = options.threads;
  j["agents"] = n;
  j["steps"] = steps;
  j["simulated_seconds"] = sim.time();
  j["wall_seconds"] = r.wall_seconds;
  j["status"] = "complete";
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
