#pragma once
// One written instant of a stored trajectory, as the readers (io/trajectory_reader.hpp) hand it to
// `shoal plot` and `shoal render`. Here, below io/, so that the output schema
// (sim/output_schema.hpp) can name the member each agents.csv column is read back into.
#include <cstddef>
#include <cstdint>
#include <vector>

namespace shoal::sim {

/// Every agent at one written instant; the columns of agents.csv, SI units, angles in radians.
struct TrajectoryFrame {
  double t = 0;           ///< s
  std::int64_t step = 0;  ///< navigation steps completed at t
  std::vector<double> x, y, theta, u1, u2, xd, yd, thetad, vd, wd, zx, zy, ztheta;
  std::vector<std::uint8_t> mode;  ///< kernels::Mode
  /// Food and predator estimates w^f, w^p (4.4), m: stored only with output.estimates (else empty).
  std::vector<double> wf_x, wf_y, wp_x, wp_y;
  /// Agents in the frame.
  std::size_t size() const { return x.size(); }
};

}  // namespace shoal::sim
