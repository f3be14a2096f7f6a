#include "sim/cpu_backend.hpp"

#include <cmath>

#include "kernels/integrate.hpp"
#include "sim/navigator.hpp"

namespace shoal::sim {
// One control substep of the predator (4.34) on the plain kernels.
void predator_substep(PredatorState& q, const kernels::ControlParams& control, double h) {
  if (!q.active) return;
  std::uint8_t mode = static_cast<std::uint8_t>(kernels::Mode::kEvade), flag = 0;
  // [choice] the predator tracks its reference with the evasion gains (k1, k2, k3) of (5.12).
  kernels::ControlParams pc = control;
  pc.law = kernels::ControlLaw::kBackstepping;
  pc.limits.enabled = false;
  const kernels::ControlView qv{.x = {&q.x, 1},
                                .y = {&q.y, 1},
                                .theta = {&q.theta, 1},
                                .xd = {&q.xd, 1},
                                .yd = {&q.yd, 1},
                                .thetad = {&q.thetad, 1},
                                .vd = {&q.vd, 1},
                                .wd = {&q.wd, 1},
                                .mode = {&mode, 1},
                                .delta_x = {},
                                .delta_y = {},
                                .u1 = {&q.u1, 1},
                                .u2 = {&q.u2, 1},
                                .x3 = {&q.x3, 1},
                                .flags = {&flag, 1}};
  kernels::control_range(pc, qv, 0, 1);
  kernels::arc_range({{&q.x, 1}, {&q.y, 1}, {&q.theta, 1}, {&q.u1, 1}, {&q.u2, 1}}, h, 0, 1);
  kernels::arc_range({{&q.xd, 1}, {&q.yd, 1}, {&q.thetad, 1}, {&q.vd, 1}, {&q.wd, 1}}, h, 0, 1);
}

kernels::ControlParams control_params(const SceneParams& p) {
  kernels::ControlParams c;
  c.law = p.control.law;
  c.evade = {p.control.k1, p.control.k2, p.control.k3};
  c.forage = {p.control.k4, p.control.k5, p.control.k6};
  c.a1 = p.control.a1;
  c.a2 = p.control.a2;
  c.a3 = p.control.a3;
  c.a4 = p.control.a4;
  c.fl_variant = p.control.fl_variant;
  c.fl_min_speed = p.control.fl_min_speed;
  c.gamma2 = p.evasion.gamma2;
  c.limits = {p.control.limits, p.control.u1_max, p.control.u2_max, p.control.du1_max, p.control.du2_max};
  c.h = p.scene.dt / static_cast<double>(p.scene.substeps);
  return c;
}

CpuBackend::CpuBackend(const SceneParams& p, FleetState initial)
    : p_(p),
      state_(std::move(initial)),
      control_(control_params(p)),
      fused_(control_.law == kernels::ControlLaw::kBackstepping && p.scene.integrator == Integrator::kZoh) {
  if (p.navigation.enabled) navigator_ = std::make_unique<Navigator>(p, state_.n);
}

CpuBackend::~CpuBackend() = default;

std::int64_t CpuBackend::navigate(std::int64_t step) {
  std::int64_t captures = 0;
  navigator_->navigate(state_, step, captures);
  return captures;
}

int CpuBackend::advance(int k, bool first) {
  FleetState& s = state_;
  if (navigator_ && k > 0) navigator_->positions_moved();
  int flagged = -1;
  if (fused_) {
    // Each agent runs its k substeps while its columns sit in registers: trig-free, the unit
    // headings resynced from the angles when the navigation step opens and carried otherwise, so
    // any split of a step into calls gives the same bits. Agents do not interact within a step,
    // nor with the predator, which then runs its own substeps.
    flagged = kernels::zoh_substeps(control_, s.zoh_view(), k, first);
  } else {
    for (int i = 0; i < k && flagged < 0; ++i) {
      kernels::ControlView cv = s.control_view();
      if (p_.scene.integrator == Integrator::kRk4) {
        kernels::closed_loop_rk4(control_, cv, {s.x, s.y, s.theta});
      } else {
        kernels::control(control_, cv);
        kernels::arc(s.plant_view(), control_.h);
      }
      kernels::arc(s.reference_view(), control_.h);
      if (first_flagged(s.flags)) flagged = i;
    }
  }
  const int predator_substeps = flagged < 0 ? k : flagged + 1;
  for (int i = 0; i < predator_substeps; ++i) predator_substep(s.predator, control_, control_.h);
  return flagged;
}

std::optional<FlaggedAgent> CpuBackend::first_flag() {
  // The lowest agent id, so the report does not depend on the thread count.
  return first_flagged_agent(state_.flags);
}

std::optional<NonFinite> CpuBackend::first_non_finite() { return find_non_finite(state_); }

NeighborLists CpuBackend::neighbors() {
  if (!navigator_) return {};
  return {navigator_->neighbors(), navigator_->counts()};
}

StepMetrics CpuBackend::metrics(std::int64_t step, double t, std::int64_t captures) {
  MetricsInput in{.p = p_, .s = state_, .neighbors = {}, .grid = {}, .step = step, .t = t, .captures = captures};
  if (navigator_) {
    in.neighbors = navigator_->neighbors();
    // Built in the navigator's scratch on the current positions; the next step reuses it.
    in.grid = navigator_->current_grid(state_);
  }
  return cpu_metrics(in);
}

void CpuBackend::restore(const FleetState& state, std::span<const std::int32_t> neighbor_ids,
                         std::span<const std::uint8_t> neighbor_counts) {
  state_ = state;
  if (navigator_) navigator_->restore(neighbor_ids, neighbor_counts);
}

std::size_t CpuBackend::bytes() const { return state_.bytes() + (navigator_ ? navigator_->bytes() : 0); }

}  // namespace shoal::sim
