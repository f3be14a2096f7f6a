// Fish-prey navigation (kernels/navigation.hpp): potential field, edges and reunion on the cell
// list, evasion decisions and references, on the state of a running fleet with its predator.
// items_per_second = agents per second.
#include "bench_support.hpp"
#include "kernels/navigation.hpp"

namespace {

using namespace shoal;

void BM_Navigation(benchmark::State& st) {
  const auto n = st.range(0);
  const auto un = static_cast<std::size_t>(n);
  sim::Simulation& simulation = bench::cached_simulation(n);
  sim::FleetState s = simulation.state();  // a copy the kernel may write
  const bench::Points pts(n);
  bench::set_threads(st);
  bench::NeighborScratch nb(un, 6);
  const kernels::GridView g = nb.build(pts, 6.0);
  nb.query(g, 6.0, 6);
  std::vector<double> vp_x(un, 0.5), vp_y(un, -0.5);
  const sim::SceneParams& p = simulation.scene().params;
  kernels::NavigationParams np;
  np.predator = true;
  np.range = p.navigation.range;
  np.reunion_range = p.navigation.reunion_range;
  const kernels::NavigationView v{s.x,  s.y,      s.theta, s.wf_x,    s.wf_y,     s.wp_x,    s.wp_y,
                                  vp_x, vp_y,     s.vg_x,  s.vg_y,    nb.rows,    nb.count,  6,
                                  g,    s.v_x,    s.v_y,   s.delta_x, s.delta_y,  s.mode,    s.xd,
                                  s.yd, s.thetad, s.vd,    s.wd,      s.evade_x0, s.evade_y0};
  for (auto _ : st) {
    kernels::navigation(np, v);
    benchmark::DoNotOptimize(s.v_x.data());
  }
  bench::set_items(st);
}
BENCHMARK(BM_Navigation)->Apply([](auto* b) { bench::size_thread_args(b); });

}  // namespace

BENCHMARK_MAIN();
