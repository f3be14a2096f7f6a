#include "gpu/zoh_substeps.hpp"

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "gpu/gl.hpp"
#include "gpu/gl_context.hpp"
#include "gpu/gpu_error.hpp"

namespace shoal::gpu {

void ZohBuffers::reshape(std::size_t agents) {
  n = agents;
  const std::size_t s = column_stride(agents), w = column_stride((agents + 3) / 4);
  plant.reshape(5, s, 8);
  reference.reshape(5, s, 8);
  drive.reshape(4, s, 8);
  inputs.reshape(3, s, 8);
  modes.reshape(1, w, 4);
  flags.reshape(1, w, 4);
  result.reshape(1, 1, 4);
}

std::size_t ZohBuffers::bytes() const {
  return plant.bytes() + reference.bytes() + drive.bytes() + inputs.bytes() + modes.bytes() + flags.bytes() +
         result.bytes();
}

void ZohBuffers::upload(const kernels::ZohView& v) {
  reshape(v.x.size());
  plant.upload(0, v.x), plant.upload(1, v.y), plant.upload(2, v.theta);
  plant.upload(3, v.cos_theta), plant.upload(4, v.sin_theta);
  reference.upload(0, v.xd), reference.upload(1, v.yd), reference.upload(2, v.thetad);
  reference.upload(3, v.cos_thetad), reference.upload(4, v.sin_thetad);
  drive.upload(0, v.vd), drive.upload(1, v.wd);
  if (!v.delta_x.empty()) {
    drive.upload(2, v.delta_x), drive.upload(3, v.delta_y);
  } else {
    const std::vector<double> zeros(n, 0.0);
    drive.upload(2, std::span<const double>(zeros)), drive.upload(3, std::span<const double>(zeros));
  }
  inputs.upload(0, v.u1), inputs.upload(1, v.u2), inputs.upload(2, v.x3);
  modes.upload_bytes(0, v.mode);
  flags.upload_bytes(0, v.flags);
}

void ZohBuffers::download(const kernels::ZohView& v) const {
  plant.download(0, v.x), plant.download(1, v.y), plant.download(2, v.theta);
  plant.download(3, v.cos_theta), plant.download(4, v.sin_theta);
  reference.download(0, v.xd), reference.download(1, v.yd), reference.download(2, v.thetad);
  reference.download(3, v.cos_thetad), reference.download(4, v.sin_thetad);
  inputs.download(0, v.u1), inputs.download(1, v.u2), inputs.download(2, v.x3);
  flags.download_bytes(0, v.flags);
}

ZohKernel::ZohKernel(GlContext& ctx)
    : program_((ctx.make_current(), "zoh_substeps.comp"), {"LOCAL_SIZE " + std::to_string(kLocalSize)}) {}

int ZohKernel::run(const kernels::ControlParams& p, ZohBuffers& b, int substeps, bool resync, bool has_delta) const {
  if (p.law != kernels::ControlLaw::kBackstepping)
    throw GpuError("gpu: the substep kernel runs backstepping only (control.law = \"fl\" has no GPU kernel)");
  const ComputeProgram& g = program_;
  g.set("n", static_cast<std::uint32_t>(b.n));
  g.set("stride", static_cast<std::uint32_t>(b.plant.stride()));
  g.set("substeps", static_cast<std::int32_t>(substeps));
  g.set("resync", static_cast<std::int32_t>(resync));
  g.set("has_delta", static_cast<std::int32_t>(has_delta));
  g.set("limits", static_cast<std::int32_t>(p.limits.enabled));
  g.set("h", p.h);
  g.set("gamma2", p.gamma2);
  if (p.limits.enabled) {
    g.set("u1_max", p.limits.u1_max), g.set("u2_max", p.limits.u2_max);
    g.set("du1_max", p.limits.du1_max), g.set("du2_max", p.limits.du2_max);
  }
  g.set("gains_evade", p.evade.k1, p.evade.k2, p.evade.k3);
  g.set("gains_forage", p.forage.k1, p.forage.k2, p.forage.k3);
  const std::int32_t none = std::numeric_limits<std::int32_t>::max();
  b.result.upload(0, std::span<const std::int32_t>(&none, 1));
  b.plant.bind(0), b.reference.bind(1), b.drive.bind(2), b.inputs.bind(3);
  b.modes.bind(4), b.flags.bind(5), b.result.bind(6);
  g.dispatch(b.n, kLocalSize);
  std::int32_t first = none;
  b.result.download(0, std::span<std::int32_t>(&first, 1));
  return first == none ? -1 : first;
}

int ZohKernel::operator()(const kernels::ControlParams& p, const kernels::ZohView& v, int substeps, bool resync) {
  scratch_.upload(v);
  const int first = run(p, scratch_, substeps, resync, !v.delta_x.empty());
  scratch_.download(v);
  return first;
}

}  // namespace shoal::gpu
