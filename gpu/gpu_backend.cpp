#include "gpu/gpu_backend.hpp"

#include <cmath>
#include <type_traits>

#include "gpu/gl_compute_context.hpp"
#include "gpu/gpu_error.hpp"
#include "gpu/zoh_substeps.hpp"
#include "sim/cpu_backend.hpp"

namespace shoal::gpu {

std::optional<std::string> gpu_backend_refusal(const sim::SceneParams& p) {
  const std::string head = "scene.backend = \"gpu\" runs scenes with ";
  if (p.navigation.enabled) return head + "navigation.enabled = false only (navigation is not on the GPU yet)";
  if (p.predator.enabled) return head + "predator.enabled = false only (the predator is not on the GPU yet)";
  if (p.control.law != kernels::ControlLaw::kBackstepping) return head + "control.law = \"backstepping\" only";
  if (p.scene.integrator != sim::Integrator::kZoh) return head + "scene.integrator = \"zoh\" only";
  return std::nullopt;
}

namespace {

class GpuBackend final : public sim::Backend {
 public:
  GpuBackend(const sim::SceneParams& p, sim::FleetState initial)
      : p_(p), state_(std::move(initial)), control_(sim::control_params(p)), zoh_(ctx_) {
    buffers_.upload(state_.zoh_view());
  }
  ~GpuBackend() override { ctx_.make_current(); }

  std::string_view name() const override { return "gpu"; }
  std::int64_t navigate(std::int64_t) override {
    throw GpuError("gpu: navigation is not on the GPU (the backend refuses such scenes)");
  }
  int advance(int k, bool first) override {
    ctx_.make_current();
    const int flagged = zoh_.run(control_, buffers_, k, first, !state_.delta_x.empty());
    stale_ = true;
    return flagged;
  }
  std::optional<sim::FlaggedAgent> first_flag() override {
    const sim::FleetState& s = state();
    for (std::size_t i = 0; i < s.n; ++i)
      if (s.flags[i] != 0) return sim::FlaggedAgent{i, s.flags[i]};
    return std::nullopt;
  }
  std::optional<sim::NonFinite> first_non_finite() override {
    // The CPU backend's scan (lowest agent, then the registry's order) on the readback.
    const sim::FleetState& s = state();
    std::optional<sim::NonFinite> found;
    sim::FleetState::for_each_column(s, [&](const sim::ColumnInfo& c, const auto& col) {
      if constexpr (std::is_same_v<typename std::decay_t<decltype(col)>::value_type, double>) {
        const std::size_t limit = std::min(col.size(), found ? static_cast<std::size_t>(found->agent) : col.size());
        for (std::size_t i = 0; i < limit; ++i) {
          if (!std::isfinite(col[i])) {
            found = sim::NonFinite{std::string(c.name), static_cast<std::int64_t>(i), col[i]};
            break;
          }
        }
      }
    });
    return found;
  }
  const sim::FleetState& state() override {
    if (stale_) {
      ctx_.make_current();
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
    ctx_.make_current();
    buffers_.upload(state_.zoh_view());
    stale_ = false;
  }
  std::size_t bytes() const override { return state_.bytes(); }

 private:
  const sim::SceneParams& p_;
  GlComputeContext ctx_;
  sim::FleetState state_;  // the host mirror: current after state(), restore() or construction
  kernels::ControlParams control_;
  ZohKernel zoh_;
  ZohBuffers buffers_;
  bool stale_ = false;
};

}  // namespace

std::unique_ptr<sim::Backend> make_gpu_backend(const sim::SceneParams& p, sim::FleetState initial) {
  if (const auto why = gpu_backend_refusal(p)) throw sim::SceneError(*why);
  return std::make_unique<GpuBackend>(p, std::move(initial));
}

void register_gpu_backend() { sim::register_backend(sim::BackendKind::kGpu, &make_gpu_backend); }

}  // namespace shoal::gpu
