#pragma once
// Integration of the unicycle (3.1) over one control substep, as data-parallel kernels.
//
// Default scheme [choice, docs/model.md s2]: zero-order hold. The controller runs once per substep h
// (a digital autopilot) and the plant moves on the exact arc for the held (u1, u2), so the plant
// integration itself has no truncation error; the sampled loop approaches the continuous-time loop
// at first order in h. Option: classical RK4 on the continuous closed loop (controller evaluated at
// every stage, reference advanced exactly to the stage time), fourth order in h.
#include <cstddef>
#include <cstdint>
#include <span>

#include "kernels/control.hpp"
#include "kernels/isa.hpp"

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
void closed_loop_rk4_range(const ControlParams& p, const ControlView& v, const PoseColumns& out, std::size_t begin,
                           std::size_t end);

/// Runs closed_loop_rk4_range over all agents on the OpenMP team.
void closed_loop_rk4(const ControlParams& p, const ControlView& v, const PoseColumns& out);

/// Columns of the fused zero-order-hold substep (backstepping): the control and plant columns,
/// writable references, and each heading kept as a unit vector (cos, sin) beside its angle.
struct ZohView {
  std::span<double> x, y, theta;             ///< plant pose, m, rad
  std::span<double> cos_theta, sin_theta;    ///< unit heading of the plant (resynced or carried)
  std::span<double> xd, yd, thetad;          ///< reference pose (5.14), m, rad
  std::span<double> cos_thetad, sin_thetad;  ///< unit heading of the reference
  std::span<const double> vd, wd;            ///< reference speed and turn rate, m/s, rad/s
  std::span<const std::uint8_t> mode;        ///< Mode
  std::span<const double> delta_x, delta_y;  ///< (5.29) potential field, m (may be empty)
  std::span<double> u1, u2;                  ///< in: last held inputs; out: inputs of the last substep
  std::span<double> x3;                      ///< zeroed for captured agents (as control_range does)
  std::span<std::uint8_t> flags;             ///< out: Flag bits are OR-ed in
};

/// `substeps` zero-order-hold substeps of h = p.h for agents [begin, end), each one the same loop
/// as control_range (backstepping) + arc_range (plant) + arc_range (reference), with no trig in
/// the loop: the headings are unit vectors rotated by (cos phi, sin phi), phi = w h, the
/// reference's rotation computed once per call, and cos/sin of the heading error come from
/// products. resync = true first sets the unit vectors from the angles (sincos_poly); false
/// carries them from the columns (a call continuing a navigation step). An agent stops at the
/// substep where it raises a flag. Returns the first flagged substep of the range (0-based), or
/// -1. Preconditions: p.law == kBackstepping; spans of equal length (delta may be empty).
int zoh_substeps_range(const ControlParams& p, const ZohView& v, int substeps, bool resync, std::size_t begin,
                       std::size_t end);

/// Runs zoh_substeps_range over all agents on the OpenMP team; returns the first flagged substep
/// over all agents (a minimum, so independent of the thread count), or -1.
int zoh_substeps(const ControlParams& p, const ZohView& v, int substeps, bool resync);

/// zoh_substeps_range compiled for one instruction set (kernels/isa.hpp; tests compare them
/// bitwise); an unsupported one runs the best supported copy.
int zoh_substeps_range_isa(SimdIsa isa, const ControlParams& p, const ZohView& v, int substeps, bool resync,
                           std::size_t begin, std::size_t end);

/// zoh_substeps_range_isa with blocks of `lanes` agents (8, 16, anything else for 32; the default
/// is 32 for AVX-512, 16 for AVX2 and SSE2), for the tests and the benchmark of the block width.
/// Every width gives the same bits.
int zoh_substeps_range_lanes_isa(SimdIsa isa, int lanes, const ControlParams& p, const ZohView& v, int substeps,
                                 bool resync, std::size_t begin, std::size_t end);

/// The plain scalar loop zoh_substeps_range is checked against (one agent at a time, early exit at
/// the first flag): the same arithmetic in the same order, so the results are bitwise equal.
int zoh_substeps_reference_range(const ControlParams& p, const ZohView& v, int substeps, bool resync, std::size_t begin,
                                 std::size_t end);

}  // namespace shoal::kernels
