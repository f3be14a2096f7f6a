// The fixed workload of the performance gate (scripts/perf-gate.sh): single-threaded, fixed seed,
// scenes/scale/fleet_10k.toml (10,000 agents, predator). Each kernel family runs inside its own
// non-inlined shoal_gate_<family> function, so callgrind's inclusive instruction count of that
// function is the family's cost; the counts are compared with bench/perf_baseline.json.
//
// SHOAL_PERF_INJECT=<family> runs that family's body twice: a deliberate slowdown that the gate
// must catch (tests/perf.cmake). It lives here in the driver, never in the kernels.
#include <omp.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "kernels/diffusion.hpp"
#include "kernels/integrate.hpp"
#include "kernels/navigation.hpp"
#include "kernels/neighbors.hpp"
#include "sim/cpu_backend.hpp"
#include "sim/grid_buffers.hpp"
#include "sim/metrics.hpp"
#include "sim/simulation.hpp"

using namespace shoal;

namespace {

struct Workload {
  sim::Simulation sim;
  sim::FleetState s;  // a copy the kernel families work on
  kernels::ControlParams control;
  sim::GridBuffers grid;
  kernels::GridView g;
  std::vector<std::int32_t> rows;
  std::vector<std::uint8_t> count, flags, active;
  std::vector<double> psi, vp_x, vp_y;  // psi: (x, y) pairs
  explicit Workload(sim::Scene scene) : sim(std::move(scene)), grid(static_cast<std::size_t>(sim.state().n)) {
    sim.step();  // a running fleet: estimates, velocities and references set
    s = sim.state();
    control = sim::control_params(sim.scene().params);
    const std::size_t n = s.n;
    rows.assign(n * 6, -1);
    count.assign(n, 0);
    flags.assign(n, 0);
    active.assign(n, 1);
    psi.assign(2 * n, 0.0);
    vp_x.assign(n, 0.5);
    vp_y.assign(n, -0.5);
  }
};

int repeats(const char* family) {
  const char* inject = std::getenv("SHOAL_PERF_INJECT");
  return inject && std::strcmp(inject, family) == 0 ? 2 : 1;
}

}  // namespace

extern "C" {

__attribute__((noinline)) void shoal_gate_grid(Workload& w) {
  for (int r = repeats("grid"); r > 0; --r) w.g = w.grid.build(6.0, w.s.x, w.s.y, w.active);
}

__attribute__((noinline)) void shoal_gate_neighbors(Workload& w) {
  for (int r = repeats("neighbors"); r > 0; --r) kernels::neighbors({6.0, 6}, w.g, {w.rows, w.count, w.flags});
}

__attribute__((noinline)) void shoal_gate_diffusion(Workload& w) {
  for (int r = repeats("diffusion"); r > 0; --r) {
    const kernels::SensingParams sp{
        1, 3, kernels::Stream::kFoodDirection, kernels::Stream::kFoodDistance, 0.01, 0.05, 1.0, 1947.0, 1947.0};
    kernels::adapt(sp, {w.s.x, w.s.y, w.s.wf_x, w.s.wf_y, w.active, w.psi});
    kernels::combine(kernels::Weights::kUniform, {w.rows, w.count, 6, w.active, w.psi, w.s.wf_x, w.s.wf_y});
  }
}

__attribute__((noinline)) void shoal_gate_navigation(Workload& w) {
  kernels::NavigationParams np;
  np.predator = true;
  sim::FleetState& s = w.s;
  const kernels::NavigationView v{s.x,    s.y,      s.theta, s.wf_x,    s.wf_y,     s.wp_x,    s.wp_y,
                                  w.vp_x, w.vp_y,   s.vg_x,  s.vg_y,    w.rows,     w.count,   6,
                                  w.g,    s.v_x,    s.v_y,   s.delta_x, s.delta_y,  s.mode,    s.xd,
                                  s.yd,   s.thetad, s.vd,    s.wd,      s.evade_x0, s.evade_y0};
  for (int r = repeats("navigation"); r > 0; --r) kernels::navigation(np, v);
}

__attribute__((noinline)) void shoal_gate_control(Workload& w) {
  // The 30 fused substeps of one navigation step.
  for (int r = repeats("control"); r > 0; --r) kernels::zoh_substeps(w.control, w.s.zoh_view(), 30, true);
}

__attribute__((noinline)) void shoal_gate_integrate(Workload& w) {
  // The plain integrators: one exact-arc pass over the references and one RK4 closed-loop step.
  for (int r = repeats("integrate"); r > 0; --r) {
    kernels::arc(w.s.reference_view(), w.control.h);
    kernels::closed_loop_rk4(w.control, w.s.control_view(), {w.s.x, w.s.y, w.s.theta});
  }
}

__attribute__((noinline)) void shoal_gate_step(Workload& w) {
  for (int r = repeats("step"); r > 0; --r) {
    w.sim.step();
    w.sim.step();
  }
}

__attribute__((noinline)) void shoal_gate_metrics(Workload& w) {
  for (int r = repeats("metrics"); r > 0; --r) {
    const sim::StepMetrics m = sim::compute_metrics(w.sim);
    if (m.components < 0) std::puts("impossible");
  }
}

}  // extern "C"

int main() {
  omp_set_num_threads(1);
  Workload w(sim::load_scene(std::string(SHOAL_SOURCE_DIR) + "/scenes/scale/fleet_10k.toml"));
  shoal_gate_grid(w);
  shoal_gate_neighbors(w);
  shoal_gate_diffusion(w);
  shoal_gate_navigation(w);
  shoal_gate_control(w);
  shoal_gate_integrate(w);
  shoal_gate_step(w);
  shoal_gate_metrics(w);
  std::printf("perf_workload: %zu agents, step index %lld\n", w.s.n, static_cast<long long>(w.sim.step_index()));
  return 0;
}
