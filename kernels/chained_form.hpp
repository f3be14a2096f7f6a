#pragma once
// Chained form of the unicycle (3.9)-(3.12): a change of coordinates for analysis, not part of
// the simulation loop.
#include "kernels/unicycle.hpp"

namespace shoal::kernels {

/// Chained-form coordinates (3.9): x1 = -theta, x2 = x cos(theta) + y sin(theta),
/// x3 = -x sin(theta) + y cos(theta).
struct ChainedState {
  double x1, x2, x3;
};

/// Chained-form inputs (3.11): v1 = u1 + x3 u2, v2 = -u2.
struct ChainedInputs {
  double v1, v2;
};

/// (3.9): pose to chained coordinates.
ChainedState to_chained(const Pose& p);

/// Inverse of (3.9): theta = -x1 (wrapped), (x, y) = R(theta) (x2, x3).
Pose from_chained(const ChainedState& c);

/// (3.11): unicycle inputs (u1, u2) at chained state c to chained inputs.
ChainedInputs to_chained_inputs(const ChainedState& c, double u1, double u2);

/// Inverse of (3.11): u2 = -v2, u1 = v1 - x3 u2.
void from_chained_inputs(const ChainedState& c, const ChainedInputs& v, double& u1, double& u2);

}  // namespace shoal::kernels
