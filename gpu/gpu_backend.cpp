#include "gpu/gpu_backend.hpp"

#include <cmath>
#include <type_traits>

#include "gpu/gl.hpp"
#include "gpu/gl_context.hpp"
#include "gpu/shader.hpp"
#include "gpu/gpu_error.hpp"
#include "gpu/zoh_substeps.hpp"
#include "sim/cpu_backend.hpp"

namespace shoal::gpu {

std::optional<std::string> gpu_backend_refusal(const sim::SceneParams& p) {
  const std::string head = "scene.backend = \"gpu\" runs scenes with ";
  if (p.navigation.enabled) return head + "navigation.enabled = false only (navigation is not on the GPU yet)";
  if (p.control.law != kernels::ControlLaw::kBackstepping) return head + "control.law = \"backstepping\" only";
  if (p.scene.integrator != sim::Integrator::kZoh) return head + "scene.integrator = \"zoh\" only";
  return std::nullopt;
}

std::vector<std::pair<std::string, std::string>> describe_context(const GlContext& ctx) {
  return {{"gl_renderer", ctx.renderer()},
          {"gl_version", ctx.version()},
          {"gl_vendor", ctx.vendor()},
          {"egl_vendor", ctx.egl_vendor()},
          {"egl_device", ctx.device()}};
}

namespace {

class GpuBackend final : public sim::Backend, public sim::DeviceAgents {
 public:
  GpuBackend(const sim::SceneParams& p, sim::FleetState initial)
      : p_(p),
        ctx_(shared_context(ContextNeeds::kCompute)),
        state_(std::move(initial)),
        control_(sim::control_params(p)),
        zoh_(*ctx_),
        frame_("frame_instances.comp", {"LOCAL_SIZE " + std::to_string(kFrameLocalSize)}) {
    buffers_.upload(state_.zoh_view());
  }
  ~GpuBackend() override { ctx_->make_current(); }

  std::string_view name() const override { return "gpu"; }
  std::vector<std::pair<std::string, std::string>> describe() const override {
    auto d = describe_context(*ctx_);
    d.emplace_back("frames_drawn_from_device", std::to_string(device_frames_));
    return d;
  }
  const sim::DeviceAgents* device_agents() override { return this; }
  const sim::FleetState& host_state() override { return state_; }  // poses as of the last readback
  void write_instances(unsigned buffer, double cx, double cy, const std::uint32_t colors[4]) const override {
    ctx_->make_current();
    frame_.set("n", static_cast<std::uint32_t>(buffers_.n));
    frame_.set("stride", static_cast<std::uint32_t>(buffers_.plant.stride()));
    frame_.set("cx", cx);
    frame_.set("cy", cy);
    frame_.set("color0", colors[0]), frame_.set("color1", colors[1]);
    frame_.set("color2", colors[2]), frame_.set("color_other", colors[3]);
    buffers_.plant.bind(0), buffers_.modes.bind(1);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, buffer);
    frame_.dispatch(buffers_.n, kFrameLocalSize);
    glMemoryBarrier(GL_VERTEX_ATTRIB_ARRAY_BARRIER_BIT);  // the draw reads what the dispatch wrote
    ++device_frames_;
  }
  std::int64_t navigate(std::int64_t) override {
    throw GpuError("gpu: navigation is not on the GPU (the backend refuses such scenes)");
  }
  int advance(int k, bool first) override {
    ctx_->make_current();
    const int flagged = zoh_.run(control_, buffers_, k, first, !state_.delta_x.empty());
    stale_ = true;
    // Without navigation a predator only flies past (s6.1): one UAV that never meets the fleet's
    // kernels, so its substeps run here on the host mirror, as the CPU backend runs them.
    const int predator_substeps = flagged < 0 ? k : flagged + 1;
    for (int i = 0; i < predator_substeps; ++i) sim::predator_substep(state_.predator, control_, control_.h);
    return flagged;
  }
  std::optional<sim::FlaggedAgent> first_flag() override {
    const sim::FleetState& s = state();
    for (std::size_t i = 0; i < s.n; ++i)
      if (s.flags[i] != 0) return sim::FlaggedAgent{i, s.flags[i]};
    return std::nullopt;
  }
  std::optional<sim::NonFinite> first_non_finite() override { return sim::find_non_finite(state()); }
  const sim::FleetState& state() override {
    if (stale_) {
      ctx_->make_current();
      buffers_.download(state_.zoh_view());
      stale_ = false;
    }
    return state_;
  }
  sim::NeighborLists neighbors() override { return {}; }
  sim::StepMetrics metrics(std::int64_t step, double t, std::int64_t captures) override {
    const sim::FleetState& s = state();
    return sim::cpu_metrics({.p = p_, .s = s, .neighbors = {}, .grid = {}, .step = step, .t = t, .captures = captures});
  }
  void restore(const sim::FleetState& state, std::span<const std::int32_t>, std::span<const std::uint8_t>) override {
    state_ = state;
    ctx_->make_current();
    buffers_.upload(state_.zoh_view());
    stale_ = false;
  }
  std::size_t bytes() const override { return state_.bytes(); }

 private:
  const sim::SceneParams& p_;
  std::shared_ptr<GlContext> ctx_;  // the process's one context (the renderer draws in it too)
  sim::FleetState state_;  // the host mirror: current after state(), restore() or construction
  kernels::ControlParams control_;
  ZohKernel zoh_;
  ZohBuffers buffers_;
  bool stale_ = false;
  static constexpr unsigned kFrameLocalSize = 128;
  ComputeProgram frame_;               // gpu/shaders/frame_instances.comp
  mutable std::int64_t device_frames_ = 0;
};

}  // namespace

std::unique_ptr<sim::Backend> make_gpu_backend(const sim::SceneParams& p, sim::FleetState initial) {
  if (const auto why = gpu_backend_refusal(p)) throw sim::SceneError(*why);
  return std::make_unique<GpuBackend>(p, std::move(initial));
}

void register_gpu_backend() { sim::register_backend(sim::BackendKind::kGpu, &make_gpu_backend); }

}  // namespace shoal::gpu
