#include "run/summary.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>

namespace shoal::sim {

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

ProgressFn terminal_progress(bool quiet) {
  if (quiet) return {};
  const bool tty = ::isatty(2) != 0;
  return [tty, last_decile = -1](std::int64_t done, std::int64_t all, double wall) mutable {
    const double frac = static_cast<double>(done) / static_cast<double>(all);
    const double eta = done > 0 ? wall * (1.0 - frac) / frac : 0.0;
    if (tty) {
      const int width = 30, fill = static_cast<int>(frac * width);
      std::fprintf(stderr, "\r[%.*s%*s] %3.0f%%  step %lld/%lld  %.1f s, ETA %.1f s", fill,
                   "##############################", width - fill, "", 100.0 * frac, static_cast<long long>(done),
                   static_cast<long long>(all), wall, eta);
      if (done == all) std::fputc('\n', stderr);
    } else {
      const int decile = static_cast<int>(frac * 10.0);
      if (decile != last_decile) {
        last_decile = decile;
        std::fprintf(stderr, "progress: %3.0f%% (step %lld/%lld, %.1f s elapsed, ETA %.1f s)\n", 100.0 * frac,
                     static_cast<long long>(done), static_cast<long long>(all), wall, eta);
      }
    }
  };
}

}  // namespace shoal::sim
