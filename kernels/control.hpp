#pragma once
// Tracking controllers (ch. 5) as a data-parallel kernel over the SoA columns: backstepping (5.12)
// while evading, (5.31) while foraging, or feedback linearisation (5.2); then the limits of 5.4.
#include <cstddef>
#include <cstdint>
#include <span>

namespace shoal::kernels {

/// Which tracking law drives the agents.
enum class ControlLaw : std::uint8_t {
  kBackstepping = 0,           ///< (5.12) / (5.31)
  kFeedbackLinearization = 1,  ///< (5.2) with the dynamic extension x3 = u1 (5.3)
};

/// How feedback linearisation forms its linear feedback.
enum class FlVariant : std::uint8_t {
  /// Our reading [choice, docs/model.md s7]: the reference's velocity and acceleration enter the error
  /// dynamics, f = x_d'' - a1 (x' - x_d') - a2 (x - x_d); reduces to (5.10) for a static reference.
  kWithReferenceVelocity = 0,
  /// The thesis's (5.10) literally: f = -a1 x' - a2 (x - x_d); lags a moving reference.
  kLiteral = 1,
};

/// Backstepping gains (k1, k2, k3) of (5.12), or (k4, k5, k6) of (5.31); dimensionless, > 0.
struct BacksteppingGains {
  double k1 = 1.0, k2 = 20.0, k3 = 90.0;
};

/// Input bounds (5.4). Speeds in m/s and rad/s, rates in m/s^2 and rad/s^2.
struct InputLimits {
  bool enabled = false;
  double u1_max = 1e300, u2_max = 1e300, du1_max = 1e300, du2_max = 1e300;
};

/// Everything the control kernel needs besides the columns.
struct ControlParams {
  ControlLaw law = ControlLaw::kBackstepping;
  BacksteppingGains evade{1.0, 20.0, 90.0};       ///< thesis s6.1: k1, k2, k3
  BacksteppingGains forage{0.5, 75.0, 20.0};      ///< thesis s6.3: k4, k5, k6
  double a1 = 2.0, a2 = 1.0, a3 = 2.0, a4 = 1.0;  ///< FL gains of (5.2), 1/s and 1/s^2
  FlVariant fl_variant = FlVariant::kWithReferenceVelocity;
  double fl_min_speed = 1e-3;  ///< FL guard: |x3| below this (m/s) is singular and flagged
  double gamma2 = 0.8;         ///< (5.30) weight of the potential field while evading, 1/s
  InputLimits limits;
  double h = 0.01;  ///< control substep, s
};

/// Columns the control kernel reads and writes; one entry per agent.
struct ControlView {
  std::span<const double> x, y, theta;             ///< pose, m and rad
  std::span<const double> xd, yd, thetad, vd, wd;  ///< reference (5.14), m, rad, m/s, rad/s
  std::span<const std::uint8_t> mode;              ///< Mode
  std::span<const double> delta_x, delta_y;        ///< (5.29) potential field, m (may be empty)
  std::span<double> u1, u2;       ///< in: previous inputs (for rate limits); out: inputs to hold over h
  std::span<double> x3;           ///< FL dynamic extension x3 = u1 (m/s), advanced by h here
  std::span<std::uint8_t> flags;  ///< out: Flag bits are OR-ed in
};

/// Computes the inputs of agents [begin, end) from their own columns only.
void control_range(const ControlParams& p, const ControlView& v, std::size_t begin, std::size_t end);

/// Runs control_range over all agents on the OpenMP team.
void control(const ControlParams& p, const ControlView& v);

}  // namespace shoal::kernels
