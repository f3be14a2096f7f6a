// Resident memory of a run: builds the scale scene at N agents (scenes/scale/fleet_1m.toml with
// fleet.count = N), runs `steps` navigation steps with the per-step metrics as the CLI does, and
// prints one JSON line with the peak resident set (VmHWM) per agent, net of the process's peak
// before the fleet existed. Usage: perf_memory N [steps] [threads] [metrics: 1 = every step (default),
// 0 = none, so that seconds_per_step is the step alone]
#include <omp.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "scene/scene.hpp"
#include "sim/metrics.hpp"
#include "sim/simulation.hpp"

namespace {

// A field of /proc/self/status in bytes (the kernel reports kB).
long long status_bytes(const std::string& key) {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind(key + ":", 0) == 0) return std::atoll(line.c_str() + key.size() + 1) * 1024;
  return -1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: perf_memory N [steps] [threads]\n");
    return 2;
  }
  const long long n = std::atoll(argv[1]);
  const int steps = argc > 2 ? std::atoi(argv[2]) : 2;
  if (argc > 3) omp_set_num_threads(std::atoi(argv[3]));
  const bool metrics = argc > 4 ? std::atoi(argv[4]) != 0 : true;
  const long long before = status_bytes("VmHWM");
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  shoal::sim::Simulation sim(shoal::sim::load_scene(std::string(SHOAL_SOURCE_DIR) + "/scenes/scale/fleet_1m.toml",
                                                    {"fleet.count=" + std::to_string(n)}));
  const auto t1 = clock::now();
  long long components = 0;
  for (int i = 0; i < steps; ++i) {
    sim.step();
    if (metrics) components = shoal::sim::compute_metrics(sim).components;
  }
  const auto t2 = clock::now();
  const long long hwm = status_bytes("VmHWM");
  const double dn = static_cast<double>(n);
  std::printf(
      "{\"agents\": %lld, \"steps\": %d, \"threads\": %d, \"vmhwm_bytes\": %lld, \"vmhwm_before_bytes\": %lld, "
      "\"bytes_per_agent\": %.1f, \"net_bytes_per_agent\": %.1f, \"columns_bytes_per_agent\": %.1f, "
      "\"setup_s\": %.3f, \"metrics\": %d, \"%s\": %.4f, \"components\": %lld}\n",
      n, steps, omp_get_max_threads(), hwm, before, static_cast<double>(hwm) / dn,
      static_cast<double>(hwm - before) / dn, static_cast<double>(sim.bytes()) / dn,
      std::chrono::duration<double>(t1 - t0).count(), metrics ? 1 : 0,
      metrics ? "seconds_per_step_with_metrics" : "seconds_per_step",
      std::chrono::duration<double>(t2 - t1).count() / (steps > 0 ? steps : 1), components);
  return 0;
}
