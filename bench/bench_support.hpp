#pragma once
// Shared set-up of the kernel benchmarks: fleets from the scale scenes (the same scenes the CLI
// and the tests use), thread-count arguments, and the per-agent counters.
//
// Every benchmark takes Args({n, threads}); items_per_second is agents (or agent-substeps, or
// agent-steps) per second. OpenMP code is timed by wall clock (UseRealTime).
#include <benchmark/benchmark.h>
#include <omp.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "kernels/grid.hpp"
#include "kernels/neighbors.hpp"
#include "scene/scene.hpp"
#include "sim/fleet_state.hpp"
#include "sim/grid_buffers.hpp"
#include "sim/simulation.hpp"

namespace shoal::bench {

/// Fleet sizes of every scaling benchmark.
inline const std::vector<std::int64_t> kSizes = {49, 1000, 10000, 100000, 1000000};

/// The scale scene at n agents: scenes/scale/fleet_1m.toml with fleet.count = n (thesis density,
/// every feature on, predator present, default substeps).
inline sim::Scene scale_scene(std::int64_t n, std::vector<std::string> sets = {}) {
  sets.push_back("fleet.count=" + std::to_string(n));
  return sim::load_scene(std::string(SHOAL_SOURCE_DIR) + "/scenes/scale/fleet_1m.toml", sets);
}

/// Registers Args({n, threads}) for every size in kSizes up to max_n and threads 1 and 2.
inline void size_thread_args(benchmark::internal::Benchmark* b, std::int64_t max_n = 1000000) {
  for (std::int64_t n : kSizes)
    if (n <= max_n)
      for (std::int64_t t : {1, 2}) b->Args({n, t});
  b->ArgNames({"n", "threads"});
  b->UseRealTime();
  b->Unit(benchmark::kMillisecond);
}

/// Sets the OpenMP team size from the benchmark's second argument.
inline int set_threads(const benchmark::State& st) {
  const int t = static_cast<int>(st.range(1));
  omp_set_num_threads(t);
  return t;
}

/// A simulation of the scale scene at n agents, advanced `warm` navigation steps so that
/// estimates, neighbour lists and references are those of a running fleet. Kept between calls
/// for the same n (building a million-agent fleet costs more than timing it).
inline sim::Simulation& cached_simulation(std::int64_t n, int warm = 1) {
  static std::unique_ptr<sim::Simulation> sim;
  static std::int64_t cached_n = -1;
  if (!sim || cached_n != n) {
    sim.reset();
    sim = std::make_unique<sim::Simulation>(scale_scene(n));
    for (int i = 0; i < warm; ++i) sim->step();
    cached_n = n;
  }
  return *sim;
}

/// Positions of a running fleet of n agents (copied), with the all-active mask.
struct Points {
  std::vector<double> x, y;
  std::vector<std::uint8_t> active;
  explicit Points(std::int64_t n) {
    const sim::FleetState& s = cached_simulation(n).state();
    x.assign(s.x.begin(), s.x.end());
    y.assign(s.y.begin(), s.y.end());
    active.assign(s.n, 1);
  }
};

/// Cell list plus neighbour rows over a set of points (the query the navigation step runs).
struct NeighborScratch {
  sim::GridBuffers grid;
  std::vector<std::int32_t> rows;
  std::vector<std::uint8_t> count, flags;
  NeighborScratch(std::size_t n, std::size_t n_max) : grid(n), rows(n * n_max, -1), count(n, 0), flags(n, 0) {}
  kernels::GridView build(const Points& p, double cell) { return grid.build(cell, p.x, p.y, p.active); }
  void query(const kernels::GridView& g, double radius, std::size_t n_max) {
    kernels::neighbors({radius, n_max}, g, {rows, count, flags});
  }
};

/// Items per second = agents per iteration times `per_agent` (substeps, steps).
inline void set_items(benchmark::State& st, double per_agent = 1.0) {
  st.SetItemsProcessed(
      static_cast<std::int64_t>(static_cast<double>(st.iterations()) * static_cast<double>(st.range(0)) * per_agent));
  st.counters["agents"] = static_cast<double>(st.range(0));
}

}  // namespace shoal::bench
