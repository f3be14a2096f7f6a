#pragma once
// The unicycle plant (3.1) for one agent: the exact arc under constant inputs, and the tracking
// errors (5.15). Inline so the range functions of several kernel families share one definition.
#include <cmath>

#include "kernels/types.hpp"

namespace shoal::kernels {

/// Planar pose: position (m) and heading (rad, wrapped to (-pi, pi]).
struct Pose {
  double x = 0, y = 0, theta = 0;
};

/// Pose after moving for h seconds with constant speed v (m/s) and turn rate w (rad/s): the exact
/// solution of (3.1), x' = v cos(theta), y' = v sin(theta), theta' = w. For |w h| small the
/// quotients sin(phi)/phi and (1 - cos(phi))/phi come from their Taylor series, so a straight line
/// (w = 0) is followed exactly and nothing divides by zero.
inline Pose arc_step(const Pose& p, double v, double w, double h) {
  const double phi = w * h;
  double sinc, cosc;  // sin(phi)/phi, (1 - cos(phi))/phi
  if (std::fabs(phi) < 1e-4) {
    const double p2 = phi * phi;
    sinc = 1.0 - p2 / 6.0;
    cosc = phi * (0.5 - p2 / 24.0);
  } else {
    sinc = std::sin(phi) / phi;
    cosc = (1.0 - std::cos(phi)) / phi;
  }
  const double c = std::cos(p.theta), s = std::sin(p.theta);
  const double d = v * h;
  return {p.x + d * (c * sinc - s * cosc), p.y + d * (s * sinc + c * cosc), wrap_angle(p.theta + phi)};
}

/// Tracking errors (5.15) of pose p against reference (xd, yd, thetad): the position error in the
/// body frame (m) and the wrapped heading error (rad).
struct TrackingError {
  double zx, zy, ztheta;
};
inline TrackingError tracking_error(const Pose& p, double xd, double yd, double thetad) {
  const double c = std::cos(p.theta), s = std::sin(p.theta);
  const double ex = xd - p.x, ey = yd - p.y;
  return {c * ex + s * ey, -s * ex + c * ey, wrap_angle(thetad - p.theta)};
}

/// Lyapunov function (5.24): V = zx^2/2 + zy^2/2 + (1 - cos ztheta)/k2.
inline double lyapunov(const TrackingError& e, double k2) {
  return 0.5 * e.zx * e.zx + 0.5 * e.zy * e.zy + (1.0 - std::cos(e.ztheta)) / k2;
}

}  // namespace shoal::kernels
