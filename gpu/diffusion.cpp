#include "gpu/diffusion.hpp"

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "gpu/gl_context.hpp"

namespace shoal::gpu {

void DiffusionBuffers::reshape(std::size_t agents, std::size_t row_length, bool own_inputs) {
  n = agents;
  n_max = row_length;
  const std::size_t s = column_stride(agents), w = column_stride((agents + 3) / 4);
  const std::size_t in = own_inputs ? 1 : 0;  // 0: a one-element placeholder
  position.reshape(2 * in, s, 8);
  estimate.reshape(2, s, 8);
  psi.reshape(2, s, 8);
  active.reshape(in, w, 4);
  rows.reshape(in, column_stride(agents * row_length), 4);
  counts.reshape(in, w, 4);
  velocity.reshape(2, s, 8);
}

namespace {

std::vector<std::string> local_size() { return {"LOCAL_SIZE " + std::to_string(DiffusionKernels::kLocalSize)}; }

// The CPU kernels keep psi as (x, y) pairs; the GPU buffer keeps its two components as columns.
void upload_pairs(ColumnBuffer& b, std::span<const double> pairs) {
  const std::size_t n = pairs.size() / 2;
  std::vector<double> x(n), y(n);
  for (std::size_t i = 0; i < n; ++i) x[i] = pairs[2 * i], y[i] = pairs[2 * i + 1];
  b.upload(0, x), b.upload(1, y);
}

void download_pairs(const ColumnBuffer& b, std::span<double> pairs) {
  const std::size_t n = pairs.size() / 2;
  std::vector<double> x(n), y(n);
  b.download(0, x), b.download(1, y);
  for (std::size_t i = 0; i < n; ++i) pairs[2 * i] = x[i], pairs[2 * i + 1] = y[i];
}

}  // namespace

DiffusionKernels::DiffusionKernels(GlContext& ctx)
    : adapt_((ctx.make_current(), "adapt.comp"), local_size()),
      combine_("combine.comp", local_size()),
      group_adapt_("group_adapt.comp", local_size()) {}

void DiffusionKernels::group_adapt(double mu_v, DiffusionBuffers& b) const {
  const ComputeProgram& g = group_adapt_;
  g.set("n", static_cast<std::uint32_t>(b.n));
  g.set("stride", static_cast<std::uint32_t>(b.estimate.stride()));
  g.set("mu_v", mu_v);
  b.estimate.bind(0), b.velocity.bind(1), b.psi.bind(3);
  g.dispatch(b.n, kLocalSize);
}

void DiffusionKernels::operator()(double mu_v, const kernels::GroupAdaptView& v) {
  scratch_.reshape(v.vg_x.size(), scratch_.n_max);
  scratch_.estimate.upload(0, v.vg_x), scratch_.estimate.upload(1, v.vg_y);
  scratch_.velocity.upload(0, v.v_x), scratch_.velocity.upload(1, v.v_y);
  group_adapt(mu_v, scratch_);
  download_pairs(scratch_.psi, v.psi);
}

void DiffusionKernels::adapt(const kernels::SensingParams& p, DiffusionBuffers& b, const DiffusionInputs& in) const {
  const ComputeProgram& g = adapt_;
  g.set("n", static_cast<std::uint32_t>(b.n));
  g.set("stride", static_cast<std::uint32_t>(b.estimate.stride()));
  g.set_u64("seed", p.seed);
  g.set_u64("step", p.step);
  g.set("direction_stream", static_cast<std::uint32_t>(p.direction_stream));
  g.set("distance_stream", static_cast<std::uint32_t>(p.distance_stream));
  g.set("noise_u", p.noise_u), g.set("noise_d", p.noise_d), g.set("mu", p.mu);
  g.set("target_x", p.target_x), g.set("target_y", p.target_y);
  in.position.bind(0), b.estimate.bind(1), in.active.bind(2), b.psi.bind(3);
  g.dispatch(b.n, kLocalSize);
}

void DiffusionKernels::combine(kernels::Weights w, DiffusionBuffers& b, const DiffusionInputs& in) const {
  const ComputeProgram& g = combine_;
  g.set("n", static_cast<std::uint32_t>(b.n));
  g.set("stride", static_cast<std::uint32_t>(b.psi.stride()));
  g.set("n_max", static_cast<std::uint32_t>(in.n_max));
  g.set("metropolis", static_cast<std::int32_t>(w == kernels::Weights::kMetropolis));
  in.rows.bind(0), in.counts.bind(1), in.active.bind(2), b.psi.bind(3), b.estimate.bind(4);
  g.dispatch(b.n, kLocalSize);
}

void DiffusionKernels::operator()(const kernels::SensingParams& p, const kernels::AdaptView& v) {
  scratch_.reshape(v.x.size(), scratch_.n_max);
  scratch_.position.upload(0, v.x), scratch_.position.upload(1, v.y);
  scratch_.estimate.upload(0, v.wx), scratch_.estimate.upload(1, v.wy);
  scratch_.active.upload_bytes(0, v.active);
  adapt(p, scratch_);
  download_pairs(scratch_.psi, v.psi);
}

void DiffusionKernels::operator()(kernels::Weights w, const kernels::CombineView& v) {
  scratch_.reshape(v.wx.size(), v.n_max);
  scratch_.rows.upload(0, v.neighbors);
  scratch_.counts.upload_bytes(0, v.count);
  scratch_.active.upload_bytes(0, v.active);
  upload_pairs(scratch_.psi, v.psi);
  scratch_.estimate.upload(0, std::span<const double>(v.wx)),
      scratch_.estimate.upload(1, std::span<const double>(v.wy));
  combine(w, scratch_);
  scratch_.estimate.download(0, v.wx), scratch_.estimate.download(1, v.wy);
}

}  // namespace shoal::gpu
