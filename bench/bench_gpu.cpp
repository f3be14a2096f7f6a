// The GPU compute kernels (gpu/) beside their CPU kernels, on the same running fleet of the scale
// scene: each Gpu benchmark keeps its columns on the device (uploaded once, as a GPU backend
// would) and waits for the kernel to finish (glFinish, or the readback of a result); each Cpu
// benchmark is the CPU driver at the given thread count. items_per_second as in the CPU suites:
// agents per second (agent-substeps for the substeps). On a machine without a GL 4.3 fp64 context
// the Gpu benchmarks report the reason as an error and the Cpu ones still run.
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "gpu/diffusion.hpp"
#include "gpu/gl_context.hpp"
#include "gpu/gpu_backend.hpp"
#include "gpu/gpu_error.hpp"
#include "gpu/grid.hpp"
#include "gpu/navigation.hpp"
#include "gpu/zoh_substeps.hpp"
#include "kernels/diffusion.hpp"
#include "kernels/integrate.hpp"
#include "kernels/navigation.hpp"
#include "sim/cpu_backend.hpp"
#include "sim/navigator.hpp"
#include "sim/simulation.hpp"
#if defined(SHOAL_BENCH_FRAMES)
#include "render/video_recorder.hpp"
#endif

namespace {

using namespace shoal;

constexpr double kRange = 6.0;
constexpr std::size_t kNmax = 6;

gpu::GlContext* context(std::string& why) {
  static std::unique_ptr<gpu::GlContext> ctx;
  static std::string error;
  static bool tried = false;
  if (!tried) {
    tried = true;
    try {
      ctx = std::make_unique<gpu::GlContext>();
    } catch (const gpu::GpuError& e) {
      error = e.what();
    }
  }
  why = error;
  if (ctx) ctx->make_current();
  return ctx.get();
}

#define SHOAL_NEED_GPU(st)             \
  std::string why_;                    \
  gpu::GlContext* ctx = context(why_); \
  if (ctx == nullptr) {                \
    (st).SkipWithError(why_.c_str());  \
    return;                            \
  }

// Sizes of this suite: 1e4 to 1e6 (llvmpipe runs the GPU kernels on the same two cores), and 1e7
// where SHOAL_BENCH_MAX_N allows it (scripts/device-check.sh on a GPU machine).
std::vector<std::int64_t> suite_sizes() {
  std::vector<std::int64_t> out = {10000, 100000, 1000000};
  const char* e = std::getenv("SHOAL_BENCH_MAX_N");
  if (e != nullptr && std::strtoll(e, nullptr, 10) >= 10000000) out.push_back(10000000);
  return out;
}

void sizes(benchmark::internal::Benchmark* b, bool threads) {
  for (std::int64_t n : suite_sizes()) {
    if (threads) {
      for (std::int64_t t : {1, 2}) b->Args({n, t});
    } else {
      b->Args({n, 0});
    }
  }
  b->ArgNames({"n", "threads"});
  b->UseRealTime();
  b->Unit(benchmark::kMillisecond);
}
void cpu_sizes(benchmark::internal::Benchmark* b) { sizes(b, true); }
void gpu_sizes(benchmark::internal::Benchmark* b) { sizes(b, false); }

struct ControlFixture {
  sim::FleetState s;
  kernels::ControlParams p;
  explicit ControlFixture(std::int64_t n) {
    sim::Simulation& simulation = bench::cached_simulation(n);
    s = simulation.state();
    p = sim::control_params(simulation.scene().params);
  }
};

// --- the fused control substeps: 30 per call, a navigation step's worth ---------------------------

void BM_Cpu_ZohFused30(benchmark::State& st) {
  ControlFixture f(st.range(0));
  bench::set_threads(st);
  for (auto _ : st) {
    kernels::zoh_substeps(f.p, f.s.zoh_view(), 30, true);
    benchmark::DoNotOptimize(f.s.x.data());
  }
  bench::set_items(st, 30.0);
}
BENCHMARK(BM_Cpu_ZohFused30)->Apply(cpu_sizes);

void BM_Gpu_ZohFused30(benchmark::State& st) {
  SHOAL_NEED_GPU(st);
  ControlFixture f(st.range(0));
  gpu::ZohKernel kernel(*ctx);
  gpu::ZohBuffers b;
  b.upload(f.s.zoh_view());
  for (auto _ : st) benchmark::DoNotOptimize(kernel.run(f.p, b, 30, true, true));  // reads the flag back
  bench::set_items(st, 30.0);
}
BENCHMARK(BM_Gpu_ZohFused30)->Apply(gpu_sizes);

void BM_Gpu_ZohUploadDownload(benchmark::State& st) {
  // What keeping the state on the device saves: the substep columns there and back once.
  SHOAL_NEED_GPU(st);
  ControlFixture f(st.range(0));
  gpu::ZohBuffers b;
  for (auto _ : st) {
    b.upload(f.s.zoh_view());
    b.download(f.s.zoh_view());
  }
  bench::set_items(st);
}
BENCHMARK(BM_Gpu_ZohUploadDownload)->Apply(gpu_sizes);

// --- ATC adapt + combine of one estimate -----------------------------------------------------------

struct DiffusionFixture {
  bench::Points pts;
  bench::NeighborScratch s;
  std::vector<double> wx, wy, psi;
  kernels::SensingParams sp{
      1, 0, kernels::Stream::kFoodDirection, kernels::Stream::kFoodDistance, 0.01, 0.05, 1.0, 118.0, 118.0};
  explicit DiffusionFixture(std::int64_t n)
      : pts(n),
        s(static_cast<std::size_t>(n), kNmax),
        wx(pts.x.size(), 100.0),
        wy(pts.x.size(), 100.0),
        psi(2 * pts.x.size()) {
    s.query(s.build(pts, kRange), kRange, kNmax);
  }
};

void BM_Cpu_AdaptCombine(benchmark::State& st) {
  DiffusionFixture f(st.range(0));
  bench::set_threads(st);
  for (auto _ : st) {
    ++f.sp.step;
    kernels::adapt(f.sp, {f.pts.x, f.pts.y, f.wx, f.wy, f.pts.active, f.psi});
    kernels::combine(kernels::Weights::kUniform, {f.s.rows, f.s.count, kNmax, f.pts.active, f.psi, f.wx, f.wy});
    benchmark::DoNotOptimize(f.wx.data());
  }
  bench::set_items(st);
}
BENCHMARK(BM_Cpu_AdaptCombine)->Apply(cpu_sizes);

void BM_Gpu_AdaptCombine(benchmark::State& st) {
  SHOAL_NEED_GPU(st);
  DiffusionFixture f(st.range(0));
  gpu::DiffusionKernels k(*ctx);
  gpu::DiffusionBuffers b;
  b.reshape(f.pts.x.size(), kNmax);
  b.position.upload(0, std::span<const double>(f.pts.x)), b.position.upload(1, std::span<const double>(f.pts.y));
  b.estimate.upload(0, std::span<const double>(f.wx)), b.estimate.upload(1, std::span<const double>(f.wy));
  b.active.upload_bytes(0, f.pts.active);
  b.rows.upload(0, std::span<const std::int32_t>(f.s.rows));
  b.counts.upload_bytes(0, f.s.count);
  for (auto _ : st) {
    ++f.sp.step;
    k.adapt(f.sp, b);
    k.combine(kernels::Weights::kUniform, b);
    ctx->finish();
  }
  bench::set_items(st);
}
BENCHMARK(BM_Gpu_AdaptCombine)->Apply(gpu_sizes);

// --- cell list, k-nearest query, nearest agent -----------------------------------------------------

void BM_Cpu_GridBuild(benchmark::State& st) {
  const bench::Points pts(st.range(0));
  bench::set_threads(st);
  bench::NeighborScratch s(pts.x.size(), kNmax);
  for (auto _ : st) benchmark::DoNotOptimize(s.build(pts, kRange).size());
  bench::set_items(st);
}
BENCHMARK(BM_Cpu_GridBuild)->Apply(cpu_sizes);

struct GpuGridFixture {
  gpu::GridKernels k;
  gpu::GridBuffers b;
  gpu::NeighborBuffers rows;
  GpuGridFixture(gpu::GlContext& ctx, const bench::Points& pts) : k(ctx) {
    b.reshape(pts.x.size());
    b.position.upload(0, std::span<const double>(pts.x)), b.position.upload(1, std::span<const double>(pts.y));
    b.active.upload_bytes(0, pts.active);
  }
};

void BM_Gpu_GridBuild(benchmark::State& st) {
  SHOAL_NEED_GPU(st);
  const bench::Points pts(st.range(0));
  GpuGridFixture f(*ctx, pts);
  for (auto _ : st) {
    f.k.build(kRange, f.b, true);
    ctx->finish();
  }
  bench::set_items(st);
}
BENCHMARK(BM_Gpu_GridBuild)->Apply(gpu_sizes);

void BM_Cpu_NeighborsWithBuild(benchmark::State& st) {
  const bench::Points pts(st.range(0));
  bench::set_threads(st);
  bench::NeighborScratch s(pts.x.size(), kNmax);
  for (auto _ : st) {
    s.query(s.build(pts, kRange), kRange, kNmax);
    benchmark::DoNotOptimize(s.rows.data());
  }
  bench::set_items(st);
}
BENCHMARK(BM_Cpu_NeighborsWithBuild)->Apply(cpu_sizes);

void BM_Gpu_NeighborsWithBuild(benchmark::State& st) {
  SHOAL_NEED_GPU(st);
  const bench::Points pts(st.range(0));
  GpuGridFixture f(*ctx, pts);
  for (auto _ : st) {
    f.k.build(kRange, f.b, true);
    f.k.neighbors({kRange, kNmax}, f.b, f.rows);
    ctx->finish();
  }
  bench::set_items(st);
}
BENCHMARK(BM_Gpu_NeighborsWithBuild)->Apply(gpu_sizes);

void BM_Gpu_NeighborsQueryOnly(benchmark::State& st) {
  SHOAL_NEED_GPU(st);
  const bench::Points pts(st.range(0));
  GpuGridFixture f(*ctx, pts);
  f.k.build(kRange, f.b, true);
  for (auto _ : st) {
    f.k.neighbors({kRange, kNmax}, f.b, f.rows);
    ctx->finish();
  }
  bench::set_items(st);
}
BENCHMARK(BM_Gpu_NeighborsQueryOnly)->Apply(gpu_sizes);

void BM_Cpu_Nearest(benchmark::State& st) {
  // One query (the predator's) on the CPU cell list: rings of cells, O(local density).
  const bench::Points pts(st.range(0));
  bench::set_threads(st);
  bench::NeighborScratch s(pts.x.size(), kNmax);
  const kernels::GridView g = s.build(pts, kRange);
  for (auto _ : st) benchmark::DoNotOptimize(kernels::nearest(g, 50.0, 50.0));
  bench::set_items(st);
}
BENCHMARK(BM_Cpu_Nearest)->Apply(cpu_sizes);

void BM_Gpu_Nearest(benchmark::State& st) {
  // One query as a full argmin over the agents (O(n) work, two dispatches, one readback).
  SHOAL_NEED_GPU(st);
  const bench::Points pts(st.range(0));
  GpuGridFixture f(*ctx, pts);
  for (auto _ : st) benchmark::DoNotOptimize(f.k.nearest(f.b, true, 50.0, 50.0));
  bench::set_items(st);
}
BENCHMARK(BM_Gpu_Nearest)->Apply(gpu_sizes);

// --- the fish-prey navigation kernel on the rows and cell list of a running fleet --------------

struct NavigationFixture {
  sim::FleetState s;
  kernels::NavigationParams np;
  bench::Points pts;
  bench::NeighborScratch nb;
  kernels::GridView g;
  std::vector<double> vp_x, vp_y;
  explicit NavigationFixture(std::int64_t n)
      : s(bench::cached_simulation(n).state()),
        np(sim::navigation_params(bench::cached_simulation(n).scene().params)),
        pts(n),
        nb(static_cast<std::size_t>(n), kNmax),
        g(nb.build(pts, kRange)),
        vp_x(static_cast<std::size_t>(n), 0.5),
        vp_y(static_cast<std::size_t>(n), -0.5) {
    nb.query(g, kRange, kNmax);
  }
  kernels::NavigationView view() {
    return {s.x,       s.y,    s.theta, s.wf_x,   s.wf_y,   s.wp_x, s.wp_y, vp_x,       vp_y,
            s.vg_x,    s.vg_y, nb.rows, nb.count, kNmax,    g,      s.v_x,  s.v_y,      s.delta_x,
            s.delta_y, s.mode, s.xd,    s.yd,     s.thetad, s.vd,   s.wd,   s.evade_x0, s.evade_y0};
  }
};

void BM_Cpu_Navigation(benchmark::State& st) {
  NavigationFixture f(st.range(0));
  bench::set_threads(st);
  const kernels::NavigationView v = f.view();
  for (auto _ : st) {
    kernels::navigation(f.np, v);
    benchmark::DoNotOptimize(f.s.v_x.data());
  }
  bench::set_items(st);
}
BENCHMARK(BM_Cpu_Navigation)->Apply(cpu_sizes);

void BM_Gpu_Navigation(benchmark::State& st) {
  SHOAL_NEED_GPU(st);
  NavigationFixture f(st.range(0));
  const std::size_t n = f.s.n;
  gpu::NavigationKernels k(*ctx);
  gpu::GridKernels grid(*ctx);
  gpu::ZohBuffers zb;
  zb.upload(f.s.zoh_view());
  gpu::DiffusionBuffers food, pred, group;
  for (gpu::DiffusionBuffers* b : {&food, &pred, &group}) b->reshape(n, 0);
  food.estimate.upload(0, std::span<const double>(f.s.wf_x)),
      food.estimate.upload(1, std::span<const double>(f.s.wf_y));
  pred.estimate.upload(0, std::span<const double>(f.s.wp_x)),
      pred.estimate.upload(1, std::span<const double>(f.s.wp_y));
  group.estimate.upload(0, std::span<const double>(f.s.vg_x)),
      group.estimate.upload(1, std::span<const double>(f.s.vg_y));
  group.velocity.upload(0, std::span<const double>(f.s.v_x)),
      group.velocity.upload(1, std::span<const double>(f.s.v_y));
  gpu::NavigationBuffers nav;
  nav.reshape(n);
  nav.nav.upload(0, std::span<const double>(f.vp_x)), nav.nav.upload(1, std::span<const double>(f.vp_y));
  GpuGridFixture gf(*ctx, f.pts);
  gf.k.build(kRange, gf.b, true);
  gf.k.neighbors({kRange, kNmax}, gf.b, gf.rows);
  for (auto _ : st) {
    k.navigate(f.np, {zb, food, pred, group, nav, gf.rows, gf.b});
    ctx->finish();
  }
  bench::set_items(st);
}
BENCHMARK(BM_Gpu_Navigation)->Apply(gpu_sizes);

// --- the whole navigation step: neighbours, diffusions, navigation, predator, 30 substeps --------

// A backend's step on the running fleet of the scale scene (the CPU one restored from the cached
// simulation's state): items_per_second is agent-steps per second, the unit.
// The scale scene at n agents on `backend`, restored to the cached running fleet's state.
std::unique_ptr<sim::Simulation> running_fleet(std::int64_t n, const char* backend) {
  gpu::register_gpu_backend();
  sim::Simulation& warm = bench::cached_simulation(n);
  auto simulation = std::make_unique<sim::Simulation>(bench::scale_scene(n, {std::string("scene.backend=") + backend}));
  const sim::NeighborLists rows = warm.backend().neighbors();
  simulation->restore(warm.state(), rows.ids, rows.counts, warm.substep_index(), warm.captures());
  return simulation;
}

void run_steps(benchmark::State& st, const char* backend) {
  const std::unique_ptr<sim::Simulation> fleet = running_fleet(st.range(0), backend);
  sim::Simulation& simulation = *fleet;
  // The step ends synchronised on the GPU too: the substep kernel's result is read back.
  for (auto _ : st) simulation.step();
  bench::set_items(st, 1.0);
}

void BM_Cpu_Step(benchmark::State& st) {
  bench::set_threads(st);
  run_steps(st, "cpu");
}
BENCHMARK(BM_Cpu_Step)->Apply(cpu_sizes);

void BM_Gpu_Step(benchmark::State& st) {
  SHOAL_NEED_GPU(st);
  run_steps(st, "gpu");
}
BENCHMARK(BM_Gpu_Step)->Apply(gpu_sizes);

// --- frames at 1920x1080: the renderer in the backend's context ---------------------------------

#if defined(SHOAL_BENCH_FRAMES)
// Draw + pixel readback of the running fleet's frames (fit camera, no trails, no MSAA), one per
// iteration, no encoder: darts by mode (Frame) or the density field (FrameDensity, what auto draws
// for the scale fleets seen whole). BM_Gpu_* draw device frames (the cameras' summary, the
// instances or the density sums from the GPU backend's state buffers, no readback of the agents),
// BM_Cpu_* the CPU backend's host columns. items_per_second is frames per second.
void run_frames(benchmark::State& st, const char* backend, sim::DrawMode draw) {
  const std::int64_t n = st.range(0);
  const std::unique_ptr<sim::Simulation> fleet = running_fleet(n, backend);
  sim::Simulation& simulation = *fleet;
  sim::SceneParams p = simulation.scene().params;
  p.video.width = 1920, p.video.height = 1080, p.video.msaa = 0;
  p.video.camera = sim::CameraMode::kFit;
  p.video.trails = false, p.video.links = false;
  p.video.draw = draw;
  render::VideoRecorder rec(p, {}, {});
  const bool device = std::string(backend) == "gpu";
  auto frame = [&] { return device ? simulation.device_frame() : simulation.frame(); };
  for (int k = 0; k < 3; ++k) rec.add_frame(frame());  // warm-up: fill the readback ring
  std::int64_t frames = 0;
  for (auto _ : st) {
    rec.add_frame(frame());
    ++frames;
  }
  rec.finish();
  st.SetItemsProcessed(frames);
  st.counters["agents"] = static_cast<double>(n);
}

void BM_Cpu_Frame(benchmark::State& st) {
  bench::set_threads(st);
  run_frames(st, "cpu", sim::DrawMode::kPoints);
}
BENCHMARK(BM_Cpu_Frame)->Apply(cpu_sizes);

void BM_Gpu_Frame(benchmark::State& st) {
  SHOAL_NEED_GPU(st);
  run_frames(st, "gpu", sim::DrawMode::kPoints);
}
BENCHMARK(BM_Gpu_Frame)->Apply(gpu_sizes);

void BM_Cpu_FrameDensity(benchmark::State& st) {
  bench::set_threads(st);
  run_frames(st, "cpu", sim::DrawMode::kDensity);
}
BENCHMARK(BM_Cpu_FrameDensity)->Apply(cpu_sizes);

void BM_Gpu_FrameDensity(benchmark::State& st) {
  SHOAL_NEED_GPU(st);
  run_frames(st, "gpu", sim::DrawMode::kDensity);
}
BENCHMARK(BM_Gpu_FrameDensity)->Apply(gpu_sizes);
#endif

}  // namespace

BENCHMARK_MAIN();
