#pragma once
// Integration of the unicycle (3.1) over one control substep, as data-parallel kernels.
//
// Default scheme [choice, MODEL.md s2]: zero-order hold. The controller runs once per substep h
// (a digital autopilot) and the plant moves on the exact arc for the held (u1, u2), so the plant
// integration itself has no truncation error; the sampled loop approaches the continuous-time loop
// at first order in h. Option: classical RK4 on the continuous closed loop (controller evaluated at
// every stage, reference advanced exactly to the stage time), fourth order in h.
#include <cstddef>
#include <span>

#include "kernels/control.hpp"

namespace shoal::kernels {

/// Poses to advance and the constant speed v (m/s) and turn rate w (rad/s) of each.
struct ArcView {
  std::span<double> x, y, theta;
  std::span<const double> v, w;
};

/// Moves agents [begin, end) along their exact arcs for h seconds.
void arc_range(const ArcView& a, double h, std::size_t begin, std::size_t end);

/// Runs arc_range over all entries on the OpenMP team. Used for the plant and for the references.
void arc(const ArcView& a, double h);

/// Poses written by the RK4 closed-loop step (the same memory the ControlView reads).
struct PoseColumns {
  std::span<double> x, y, theta;
};

/// One RK4 step of the continuous closed loop for agents [begin, end): pose (and x3 for FL)
/// advance by h with the control law evaluated at each stage; u1, u2 receive the stage-1 inputs.
/// Rate limits do not apply (the scene validator refuses them with this scheme).
void closed_loop_rk4_range(const ControlParams& p, const ControlView& v, const PoseColumns& out,
                           std::size_t begin, std::size_t end);

/// Runs closed_loop_rk4_range over all agents on the OpenMP team.
void closed_loop_rk4(const ControlParams& p, const ControlView& v, const PoseColumns& out);

}  // namespace shoal::kernels
