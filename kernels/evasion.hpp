#pragma once
// Evasion (4.25)-(4.31): the heading of the straight escape line, by the side rule we build and
// by the literal quadrant table 4.3 (kept for the property test that compares the two).
#include <cmath>

#include "kernels/navigation_agent.hpp"

namespace shoal::kernels {

// evasion_heading (the side rule) and kMinPredatorSpeed are in kernels/navigation_agent.hpp,
// written in the common subset of C++ and GLSL that the GPU kernel includes too.

/// Table 4.3 read literally, angles in degrees: theta_np is the bearing from the agent to the
/// predator (+-180), theta_p the predator's heading. Returns theta_d in degrees, unwrapped.
inline double evasion_heading_table_deg(double theta_p, double theta_np, double theta_c) {
  if (theta_np <= 0) return theta_p > theta_np + 180.0 ? theta_p - theta_c : theta_p + theta_c;  // rows 1, 2
  return theta_p >= theta_np - 180.0 ? theta_p - theta_c : theta_p + theta_c;                    // rows 3, 4
}

}  // namespace shoal::kernels
