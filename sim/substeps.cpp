#include "sim/substeps.hpp"

#include "kernels/integrate.hpp"
#include "sim/backend.hpp"

namespace shoal::sim {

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

void predator_substeps(PredatorState& q, const kernels::ControlParams& control, int k, int flagged) {
  const int substeps = flagged < 0 ? k : flagged + 1;
  for (int i = 0; i < substeps; ++i) predator_substep(q, control, control.h);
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
  c.h = control_substep(p);
  return c;
}

FleetSubsteps::FleetSubsteps(const SceneParams& p)
    : control_(control_params(p)),
      integrator_(p.scene.integrator),
      fused_(control_.law == kernels::ControlLaw::kBackstepping && integrator_ == Integrator::kZoh) {}

int FleetSubsteps::advance(FleetState& s, int k, bool first, FleetParts* parts) const {
  // This part's first flagged substep (-1: none) -> the fleet's.
  const auto over_parts = [parts](int mine) { return parts != nullptr ? parts->first_flagged_substep(mine) : mine; };
  // A part may hold no agent (an MPI rank whose strip is empty): it still takes part in the
  // reductions.
  const bool any = s.n > 0;
  int flagged = -1;
  if (fused_) {
    // Each agent runs its k substeps while its columns sit in registers: trig-free, the unit
    // headings resynced from the angles when the navigation step opens and carried otherwise, so
    // any split of a step into calls gives the same bits. Agents do not interact within a step,
    // nor with the predator, which then runs its own substeps.
    flagged = over_parts(any ? kernels::zoh_substeps(control_, s.zoh_view(), k, first) : -1);
  } else {
    for (int i = 0; i < k && flagged < 0; ++i) {
      if (any) {
        kernels::ControlView cv = s.control_view();
        if (integrator_ == Integrator::kRk4) {
          kernels::closed_loop_rk4(control_, cv, {s.x, s.y, s.theta});
        } else {
          kernels::control(control_, cv);
          kernels::arc(s.plant_view(), control_.h);
        }
        kernels::arc(s.reference_view(), control_.h);
      }
      flagged = over_parts(first_flagged(s.flags) ? i : -1);
    }
  }
  predator_substeps(s.predator, control_, k, flagged);
  return flagged;
}

}  // namespace shoal::sim
