#include "sim/fleet_state.hpp"

#include <type_traits>

namespace shoal::sim {

void FleetState::resize(std::size_t agents, bool navigation) {
  n = agents;
  static_assert(static_cast<int>(kernels::Mode::kForage) == 0, "zeroed mode column = forage");
  for_each_column(*this, [&](const ColumnInfo& c, auto& col) {
    using T = typename std::decay_t<decltype(col)>::value_type;
    col.assign(c.tag == ColumnTag::kNavigation && !navigation ? 0 : n, T{});
  });
}

kernels::ControlView FleetState::control_view() {
  return {x, y, theta, xd, yd, thetad, vd, wd, mode, delta_x, delta_y, u1, u2, x3, flags};
}

kernels::ArcView FleetState::plant_view() { return {x, y, theta, u1, u2}; }

kernels::ArcView FleetState::reference_view() { return {xd, yd, thetad, vd, wd}; }

kernels::ZohView FleetState::zoh_view() {
  return {x,  y,  theta, cos_theta, sin_theta, xd, yd, thetad, cos_thetad, sin_thetad,
          vd, wd, mode,  delta_x,   delta_y,   u1, u2, x3,     flags};
}

std::size_t FleetState::bytes() const {
  std::size_t b = 0;
  for_each_column(*this, [&](const ColumnInfo&, const auto& col) {
    b += col.capacity() * sizeof(typename std::decay_t<decltype(col)>::value_type);
  });
  return b;
}

}  // namespace shoal::sim
