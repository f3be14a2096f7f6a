#include "sim/fleet_state.hpp"

namespace shoal::sim {

void FleetState::resize(std::size_t agents, bool navigation) {
  n = agents;
  for (Column<double>* c : {&x, &y, &theta, &u1, &u2, &x3, &xd, &yd, &thetad, &vd, &wd, &cos_theta, &sin_theta,
                            &cos_thetad, &sin_thetad})
    c->assign(n, 0.0);
  mode.assign(n, static_cast<std::uint8_t>(kernels::Mode::kForage));
  flags.assign(n, 0);
  caught.assign(n, 0);
  const std::size_t m = navigation ? n : 0;
  for (Column<double>* c : {&wf_x, &wf_y, &wp_x, &wp_y, &wp_prev_x, &wp_prev_y, &vg_x, &vg_y, &v_x, &v_y, &delta_x,
                            &delta_y, &evade_x0, &evade_y0})
    c->assign(m, 0.0);
}

kernels::ControlView FleetState::control_view() {
  return {x, y, theta, xd, yd, thetad, vd, wd, mode, delta_x, delta_y, u1, u2, x3, flags};
}

kernels::ArcView FleetState::plant_view() { return {x, y, theta, u1, u2}; }

kernels::ArcView FleetState::reference_view() { return {xd, yd, thetad, vd, wd}; }

kernels::ZohView FleetState::zoh_view() {
  return {x,  y,  theta, cos_theta, sin_theta, xd,      yd,      thetad, cos_thetad, sin_thetad,
          vd, wd, mode,  delta_x,   delta_y,   u1,      u2,      x3,     flags};
}

std::size_t FleetState::bytes() const {
  std::size_t b = 0;
  for (const Column<double>* c : {&x, &y, &theta, &u1, &u2, &x3, &xd, &yd, &thetad, &vd, &wd, &cos_theta,
                                  &sin_theta, &cos_thetad, &sin_thetad, &wf_x, &wf_y, &wp_x,
                                  &wp_y, &wp_prev_x, &wp_prev_y, &vg_x, &vg_y, &v_x, &v_y, &delta_x, &delta_y,
                                  &evade_x0, &evade_y0})
    b += c->capacity() * sizeof(double);
  return b + mode.capacity() + flags.capacity() + caught.capacity();
}

}  // namespace shoal::sim
