#include "gpu/navigation.hpp"

#include <string>
#include <vector>

#include "gpu/diffusion.hpp"
#include "gpu/gl.hpp"
#include "gpu/gl_context.hpp"
#include "gpu/gpu_error.hpp"
#include "gpu/grid.hpp"
#include "gpu/zoh_substeps.hpp"

namespace shoal::gpu {

void NavigationBuffers::reshape(std::size_t agents) {
  n = agents;
  const std::size_t s = column_stride(agents), w = column_stride((agents + 3) / 4);
  nav.reshape(4, s, 8);
  wp_prev.reshape(2, s, 8);
  caught.reshape(1, w, 4);
  counter.reshape(1, 1, 4);
}

namespace {

std::vector<std::string> local_size() { return {"LOCAL_SIZE " + std::to_string(NavigationKernels::kLocalSize)}; }

}  // namespace

void check_navigation_limits(GlContext& ctx) {
  ctx.make_current();
  GLint blocks = 0;
  glGetIntegerv(GL_MAX_COMPUTE_SHADER_STORAGE_BLOCKS, &blocks);
  if (blocks < kNavigationStorageBlocks)
    throw GpuError("gpu: " + ctx.renderer() + " gives " + std::to_string(blocks) +
                   " shader storage blocks per compute shader (GL_MAX_COMPUTE_SHADER_STORAGE_BLOCKS); the "
                   "navigation kernel needs " +
                   std::to_string(kNavigationStorageBlocks));
}

NavigationKernels::NavigationKernels(GlContext& ctx)
    : navigation_((check_navigation_limits(ctx), "navigation.comp"), local_size()),
      active_("active.comp", local_size()),
      predator_velocity_("predator_velocity.comp", local_size()),
      captures_("captures.comp", local_size()) {}

void NavigationKernels::active(const ColumnBuffer& modes, std::size_t n, ColumnBuffer& active) const {
  active_.set("n", static_cast<std::uint32_t>(n));
  modes.bind(0), active.bind(1);
  active_.dispatch((n + 3) / 4, kLocalSize);
}

void NavigationKernels::predator_velocity(double inv_dt, const DiffusionBuffers& pred, NavigationBuffers& b) const {
  const ComputeProgram& g = predator_velocity_;
  g.set("n", static_cast<std::uint32_t>(b.n));
  g.set("stride", static_cast<std::uint32_t>(b.nav.stride()));
  g.set("inv_dt", inv_dt);
  pred.estimate.bind(0), b.wp_prev.bind(1), b.nav.bind(2);
  g.dispatch(b.n, kLocalSize);
}

void NavigationKernels::navigate(const kernels::NavigationParams& p, const NavigationDevice& d) const {
  const ComputeProgram& g = navigation_;
  g.set("n", static_cast<std::uint32_t>(d.zoh.n));
  g.set("stride", static_cast<std::uint32_t>(d.zoh.plant.stride()));
  g.set("n_max", static_cast<std::uint32_t>(d.rows.n_max));
  g.set("table", static_cast<std::uint32_t>(d.grid.table));
  g.set("entry_stride", static_cast<std::uint32_t>(d.grid.entry_pos.stride()));
  g.set("log2_table", static_cast<std::int32_t>(d.grid.log2_table));
  g.set("inv_cell", d.grid.inv_cell);
  g.set("dt", p.dt), g.set("r_p", p.r_p), g.set("spacing", p.spacing);
  g.set("reunion_range", p.reunion_range), g.set("range", p.range);
  g.set("alpha", p.alpha), g.set("beta", p.beta), g.set("lambda", p.lambda), g.set("gamma", p.gamma);
  g.set("v_max", p.v_max), g.set("food_softening", p.food_softening);
  g.set("v_e", p.v_e), g.set("theta_c", p.theta_c), g.set("predator_theta", p.predator_theta);
  g.set("exit_margin", p.exit_margin);
  g.set("predator", static_cast<std::int32_t>(p.predator));
  g.set("replan", static_cast<std::int32_t>(p.replan));
  g.set("side_from_truth", static_cast<std::int32_t>(p.side_from_truth));
  d.zoh.plant.bind(0), d.food.estimate.bind(1), d.pred.estimate.bind(2), d.nav.nav.bind(3);
  d.group.estimate.bind(4), d.group.velocity.bind(5), d.rows.rows.bind(6), d.rows.counts.bind(7);
  d.grid.start.bind(8), d.grid.entry_pos.bind(9), d.grid.entry_int.bind(10);
  d.zoh.drive.bind(11), d.zoh.reference.bind(12), d.zoh.modes.bind(13), d.zoh.flags.bind(14);
  g.dispatch(d.zoh.n, kLocalSize);
}

std::int64_t NavigationKernels::captures(const ZohBuffers& zoh, const ColumnBuffer& active, NavigationBuffers& b,
                                         double qx, double qy, double radius, bool remove) const {
  if (b.n == 0 || !(radius >= 0.0)) return 0;  // for_each_within visits nothing
  const ComputeProgram& g = captures_;
  b.counter.fill32(0, 0u);
  g.set("n", static_cast<std::uint32_t>(b.n));
  g.set("stride", static_cast<std::uint32_t>(zoh.plant.stride()));
  g.set("qx", qx), g.set("qy", qy);
  g.set("r2", radius * radius);
  g.set("remove_captured", static_cast<std::int32_t>(remove));
  zoh.plant.bind(0), active.bind(1), b.caught.bind(2), zoh.modes.bind(3), b.counter.bind(4);
  g.dispatch((b.n + 3) / 4, kLocalSize);  // an invocation a word: four agents' bytes
  std::uint32_t count = 0;
  b.counter.download(0, std::span<std::uint32_t>(&count, 1));
  return static_cast<std::int64_t>(count);
}

}  // namespace shoal::gpu
