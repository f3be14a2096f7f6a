#pragma once
// The tracking laws for one agent, shared by the control kernel (zero-order hold) and the RK4
// closed-loop integrator. Inline: each call site is inside a kernel's inner loop.
#include <Eigen/Dense>
#include <cmath>

#include "kernels/agent_math.hpp"  // clamp_to
#include "kernels/control.hpp"
#include "kernels/unicycle.hpp"

namespace shoal::kernels {

/// A reference point of (5.14): pose, speed v (m/s) and turn rate w (rad/s).
struct Reference {
  double x, y, theta, v, w;
};

/// Inputs of one agent: speed u1 (m/s), turn rate u2 (rad/s), and u3 = du1/dt (m/s^2) for FL.
struct Inputs {
  double u1 = 0, u2 = 0, u3 = 0;
};

/// Backstepping (5.12)/(5.31): u1 = v cos(zt) + k1 zx, u2 = k2 v zy + w + k3 v sin(zt).
inline Inputs backstepping(const BacksteppingGains& k, const Pose& p, const Reference& r) {
  const TrackingError e = tracking_error(p, r.x, r.y, r.theta);
  Inputs in;
  in.u1 = r.v * std::cos(e.ztheta) + k.k1 * e.zx;
  in.u2 = k.k2 * r.v * e.zy + r.w + k.k3 * r.v * std::sin(e.ztheta);
  return in;
}

/// Feedback linearisation (5.2) with the dynamic extension x3 = u1, u3 = du1/dt (5.3).
/// Returns false (and zero inputs) when |x3| < guard: the decoupling matrix is singular there.
inline bool feedback_linearization(const ControlParams& p, const Pose& q, double x3, const Reference& r, Inputs& out) {
  out = Inputs{x3, 0.0, 0.0};
  if (!(std::fabs(x3) >= p.fl_min_speed)) return false;
  const double c = std::cos(q.theta), s = std::sin(q.theta);
  Eigen::Vector2d f;
  if (p.fl_variant == FlVariant::kLiteral) {
    // (5.10) as written: the reference's velocity is taken as zero (5.5).
    f << -p.a1 * (x3 * c) - p.a2 * (q.x - r.x), -p.a3 * (x3 * s) - p.a4 * (q.y - r.y);
  } else {
    // [choice] error dynamics with the moving reference: zeta'' + a1 zeta' + a2 zeta = 0.
    const double cd = std::cos(r.theta), sd = std::sin(r.theta);
    const double xd_dot = r.v * cd, yd_dot = r.v * sd;
    const double xd_ddot = -r.v * r.w * sd, yd_ddot = r.v * r.w * cd;
    f << xd_ddot - p.a1 * (x3 * c - xd_dot) - p.a2 * (q.x - r.x),
        yd_ddot - p.a3 * (x3 * s - yd_dot) - p.a4 * (q.y - r.y);
  }
  // Decoupling matrix of (5.2); det = x3, non-zero by the guard above.
  Eigen::Matrix2d m;
  m << c, -x3 * s, s, x3 * c;
  const Eigen::Vector2d u = m.inverse() * f;
  out.u3 = u(0);
  out.u2 = u(1);
  return true;
}

}  // namespace shoal::kernels
