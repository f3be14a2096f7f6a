#include "kernels/chained_form.hpp"

#include <cmath>

namespace shoal::kernels {

ChainedState to_chained(const Pose& p) {
  const double c = std::cos(p.theta), s = std::sin(p.theta);
  return {-p.theta, p.x * c + p.y * s, -p.x * s + p.y * c};
}

Pose from_chained(const ChainedState& q) {
  const double theta = -q.x1;
  const double c = std::cos(theta), s = std::sin(theta);
  // (x2, x3) are (x, y) rotated by -theta; rotate back.
  return {q.x2 * c - q.x3 * s, q.x2 * s + q.x3 * c, wrap_angle(theta)};
}

ChainedInputs to_chained_inputs(const ChainedState& q, double u1, double u2) { return {u1 + q.x3 * u2, -u2}; }

void from_chained_inputs(const ChainedState& q, const ChainedInputs& v, double& u1, double& u2) {
  u2 = -v.v2;
  u1 = v.v1 - q.x3 * u2;
}

}  // namespace shoal::kernels
