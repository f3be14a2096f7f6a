#pragma once
// Evasion (4.25)-(4.31): the heading of the straight escape line, by the side rule we build and
// by the literal quadrant table 4.3 (kept for the property test that compares the two).
#include <cmath>

#include "kernels/agent_math.hpp"
#include "kernels/types.hpp"

namespace shoal::kernels {

/// Predator speeds below this (m/s) carry no usable heading.
inline constexpr double kMinPredatorSpeed = 1e-9;

/// Escape heading theta_d (rad) for an agent at (ax, ay) and a predator estimated at (px, py)
/// moving with velocity (vx, vy): [MODEL.md s5] theta_p - theta_c if the agent is to the right of
/// the predator's line of travel, theta_p + theta_c if to the left (sign of heading x (agent -
/// predator)). Without a usable velocity the predator is taken to head straight at the agent, which
/// is row 2 of table 4.3: theta_p + theta_c.
inline double evasion_heading(double ax, double ay, double px, double py, double vx, double vy, double theta_c) {
  const double rx = ax - px, ry = ay - py;
  if (hypot_poly(vx, vy) < kMinPredatorSpeed) return wrap_angle(atan2_poly(ry, rx) + theta_c);
  const double theta_p = atan2_poly(vy, vx);
  const double cross = vx * ry - vy * rx;  // > 0: agent left of the predator's travel
  return wrap_angle(cross < 0 ? theta_p - theta_c : theta_p + theta_c);
}

/// Table 4.3 read literally, angles in degrees: theta_np is the bearing from the agent to the
/// predator (+-180), theta_p the predator's heading. Returns theta_d in degrees, unwrapped.
inline double evasion_heading_table_deg(double theta_p, double theta_np, double theta_c) {
  if (theta_np <= 0) return theta_p > theta_np + 180.0 ? theta_p - theta_c : theta_p + theta_c;  // rows 1, 2
  return theta_p >= theta_np - 180.0 ? theta_p - theta_c : theta_p + theta_c;                      // rows 3, 4
}

}  // namespace shoal::kernels
