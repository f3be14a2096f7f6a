#pragma once
// FleetState: the whole state of the swarm as aligned structure-of-arrays columns, plus the
// predator. Kernels see it through views of spans; only sim/ owns and resizes it.
#include <cstddef>
#include <cstdint>
#include <span>

#include "kernels/control.hpp"
#include "kernels/integrate.hpp"
#include "kernels/types.hpp"
#include "sim/column.hpp"

namespace shoal::sim {

/// The predator of (4.34): one nonholonomic UAV, tracked by the backstepping controller.
struct PredatorState {
  bool active = false;
  double x = 0, y = 0, theta = 0;            ///< pose, m, rad
  double u1 = 0, u2 = 0;                     ///< inputs, m/s, rad/s
  double x3 = 0;                             ///< unused FL extension (keeps the control view uniform)
  double xd = 0, yd = 0, thetad = 0;         ///< reference of (4.34), m, rad
  double vd = 0, wd = 0;                     ///< reference speed and turn rate, m/s, rad/s
  std::int64_t target = -1;                  ///< id of the agent it chases
  double wn_x = 0, wn_y = 0;                 ///< its estimate w^n of the target's position (4.34), m
};

/// The fleet's state, one entry per agent in every column.
struct FleetState {
  std::size_t n = 0;
  // Plant (3.1)
  Column<double> x, y, theta;       ///< pose, m, rad in (-pi, pi]
  Column<double> u1, u2;            ///< inputs held over the current substep, m/s, rad/s
  Column<double> x3;                ///< FL dynamic extension x3 = u1 (5.3), m/s
  // Reference (5.14)
  Column<double> xd, yd, thetad;    ///< reference pose, m, rad
  Column<double> vd, wd;            ///< reference speed and turn rate, m/s, rad/s
  // Unit headings (cos, sin) of theta and thetad for the fused substep kernel: derived state,
  // resynced from the angles at the start of every navigation step (so never drifting), carried
  // between the substeps of a step when they run one at a time.
  Column<double> cos_theta, sin_theta, cos_thetad, sin_thetad;
  Column<std::uint8_t> mode;        ///< kernels::Mode
  Column<std::uint8_t> flags;       ///< kernels::Flag bits raised during the current step
  Column<std::uint8_t> caught;      ///< 1 once the predator has come within its capture radius
  // Navigation (ch. 4); sized only when navigation is enabled
  Column<double> wf_x, wf_y;        ///< food estimate w^f_k (4.4), m
  Column<double> wp_x, wp_y;        ///< predator estimate w^p_k (4.4), m
  Column<double> wp_prev_x, wp_prev_y;  ///< previous predator estimate, for (4.33), m
  Column<double> vg_x, vg_y;        ///< group velocity v^g_k (4.23), m/s
  Column<double> v_x, v_y;          ///< fish-prey velocity v_k (4.24), m/s
  Column<double> delta_x, delta_y;  ///< potential field delta_k (4.19), m
  Column<double> evade_x0, evade_y0;  ///< evasion anchor x(t0) of (4.25), m
  PredatorState predator;

  /// Resizes every plant and reference column to n agents (zeroed); navigation columns too if asked.
  void resize(std::size_t agents, bool navigation);

  /// View for the control kernel over all agents (potential field included when sized).
  kernels::ControlView control_view();
  /// View moving the plant along its arcs with the held inputs.
  kernels::ArcView plant_view();
  /// View moving the references along their arcs (5.14).
  kernels::ArcView reference_view();
  /// View for the fused zero-order-hold substep kernel (kernels::zoh_substeps).
  kernels::ZohView zoh_view();

  /// Bytes held by the columns.
  std::size_t bytes() const;
};

}  // namespace shoal::sim
