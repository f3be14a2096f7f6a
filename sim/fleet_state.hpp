#pragma once
// FleetState: the whole state of the swarm as aligned structure-of-arrays columns, plus the
// predator. Kernels see it through views of spans; only sim/ owns and resizes it.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "kernels/control.hpp"
#include "kernels/integrate.hpp"
#include "kernels/types.hpp"
#include "sim/column.hpp"

namespace shoal::sim {

/// What a column (or predator field) of the state is; consumers pick columns by tag.
enum class ColumnTag : std::uint8_t {
  kPlant,       ///< pose, inputs and status of the plant (3.1): always sized
  kReference,   ///< the reference each agent tracks (5.14): always sized
  kDerived,     ///< recomputed from other columns (unit headings): checkpointed, not hashed
  kNavigation,  ///< estimates and fish-prey terms (ch. 4): sized only with navigation
};

/// Name and tag of one column, as the registry hands it to a visitor.
struct ColumnInfo {
  std::string_view name;  ///< also the checkpoint record ("column.<name>") and HDF5 name
  ColumnTag tag;
};

/// The predator of (4.34): one nonholonomic UAV, tracked by the backstepping controller.
struct PredatorState {
  bool active = false;
  double x = 0, y = 0, theta = 0;     ///< pose, m, rad
  double u1 = 0, u2 = 0;              ///< inputs, m/s, rad/s
  double x3 = 0;                      ///< unused FL extension (keeps the control view uniform)
  double xd = 0, yd = 0, thetad = 0;  ///< reference of (4.34), m, rad
  double vd = 0, wd = 0;              ///< reference speed and turn rate, m/s, rad/s
  std::int64_t target = -1;           ///< id of the agent it chases
  double wn_x = 0, wn_y = 0;          ///< its estimate w^n of the target's position (4.34), m

  /// The one list of the predator's real fields: f(ColumnInfo, double&) for each, in a fixed
  /// order (x3 is unused by the predator: tagged derived, so it is not hashed).
  template <class Self, class F>
  static void for_each_field(Self& q, F&& f) {
    f(ColumnInfo{"x", ColumnTag::kPlant}, q.x);
    f(ColumnInfo{"y", ColumnTag::kPlant}, q.y);
    f(ColumnInfo{"theta", ColumnTag::kPlant}, q.theta);
    f(ColumnInfo{"u1", ColumnTag::kPlant}, q.u1);
    f(ColumnInfo{"u2", ColumnTag::kPlant}, q.u2);
    f(ColumnInfo{"x3", ColumnTag::kDerived}, q.x3);
    f(ColumnInfo{"xd", ColumnTag::kReference}, q.xd);
    f(ColumnInfo{"yd", ColumnTag::kReference}, q.yd);
    f(ColumnInfo{"thetad", ColumnTag::kReference}, q.thetad);
    f(ColumnInfo{"vd", ColumnTag::kReference}, q.vd);
    f(ColumnInfo{"wd", ColumnTag::kReference}, q.wd);
    f(ColumnInfo{"wn_x", ColumnTag::kNavigation}, q.wn_x);
    f(ColumnInfo{"wn_y", ColumnTag::kNavigation}, q.wn_y);
  }
};

/// The fleet's state, one entry per agent in every column.
struct FleetState {
  std::size_t n = 0;
  // Plant (3.1)
  Column<double> x, y, theta;  ///< pose, m, rad in (-pi, pi]
  Column<double> u1, u2;       ///< inputs held over the current substep, m/s, rad/s
  Column<double> x3;           ///< FL dynamic extension x3 = u1 (5.3), m/s
  // Reference (5.14)
  Column<double> xd, yd, thetad;  ///< reference pose, m, rad
  Column<double> vd, wd;          ///< reference speed and turn rate, m/s, rad/s
  // Unit headings (cos, sin) of theta and thetad for the fused substep kernel: derived state,
  // resynced from the angles at the start of every navigation step (so never drifting), carried
  // between the substeps of a step when they run one at a time.
  Column<double> cos_theta, sin_theta, cos_thetad, sin_thetad;
  Column<std::uint8_t> mode;    ///< kernels::Mode
  Column<std::uint8_t> flags;   ///< kernels::Flag bits raised during the current step
  Column<std::uint8_t> caught;  ///< 1 once the predator has come within its capture radius
  // Navigation (ch. 4); sized only when navigation is enabled
  Column<double> wf_x, wf_y;            ///< food estimate w^f_k (4.4), m
  Column<double> wp_x, wp_y;            ///< predator estimate w^p_k (4.4), m
  Column<double> wp_prev_x, wp_prev_y;  ///< previous predator estimate, for (4.33), m
  Column<double> vg_x, vg_y;            ///< group velocity v^g_k (4.23), m/s
  Column<double> v_x, v_y;              ///< fish-prey velocity v_k (4.24), m/s
  Column<double> delta_x, delta_y;      ///< potential field delta_k (4.19), m
  Column<double> evade_x0, evade_y0;    ///< evasion anchor x(t0) of (4.25), m
  PredatorState predator;

  /// The column registry: calls f(ColumnInfo, column&) for every column, in one fixed order (the
  /// checkpoint's and the non-finite guard's). Resize, bytes, checkpoints, the state hash, the
  /// guard and backend readback all iterate this list, so adding a column is one line here.
  template <class Self, class F>
  static void for_each_column(Self& s, F&& f) {
    using T = ColumnTag;
    f(ColumnInfo{"x", T::kPlant}, s.x);
    f(ColumnInfo{"y", T::kPlant}, s.y);
    f(ColumnInfo{"theta", T::kPlant}, s.theta);
    f(ColumnInfo{"u1", T::kPlant}, s.u1);
    f(ColumnInfo{"u2", T::kPlant}, s.u2);
    f(ColumnInfo{"x3", T::kPlant}, s.x3);
    f(ColumnInfo{"xd", T::kReference}, s.xd);
    f(ColumnInfo{"yd", T::kReference}, s.yd);
    f(ColumnInfo{"thetad", T::kReference}, s.thetad);
    f(ColumnInfo{"vd", T::kReference}, s.vd);
    f(ColumnInfo{"wd", T::kReference}, s.wd);
    f(ColumnInfo{"cos_theta", T::kDerived}, s.cos_theta);
    f(ColumnInfo{"sin_theta", T::kDerived}, s.sin_theta);
    f(ColumnInfo{"cos_thetad", T::kDerived}, s.cos_thetad);
    f(ColumnInfo{"sin_thetad", T::kDerived}, s.sin_thetad);
    f(ColumnInfo{"mode", T::kPlant}, s.mode);
    f(ColumnInfo{"flags", T::kPlant}, s.flags);
    f(ColumnInfo{"caught", T::kPlant}, s.caught);
    f(ColumnInfo{"wf_x", T::kNavigation}, s.wf_x);
    f(ColumnInfo{"wf_y", T::kNavigation}, s.wf_y);
    f(ColumnInfo{"wp_x", T::kNavigation}, s.wp_x);
    f(ColumnInfo{"wp_y", T::kNavigation}, s.wp_y);
    f(ColumnInfo{"wp_prev_x", T::kNavigation}, s.wp_prev_x);
    f(ColumnInfo{"wp_prev_y", T::kNavigation}, s.wp_prev_y);
    f(ColumnInfo{"vg_x", T::kNavigation}, s.vg_x);
    f(ColumnInfo{"vg_y", T::kNavigation}, s.vg_y);
    f(ColumnInfo{"v_x", T::kNavigation}, s.v_x);
    f(ColumnInfo{"v_y", T::kNavigation}, s.v_y);
    f(ColumnInfo{"delta_x", T::kNavigation}, s.delta_x);
    f(ColumnInfo{"delta_y", T::kNavigation}, s.delta_y);
    f(ColumnInfo{"evade_x0", T::kNavigation}, s.evade_x0);
    f(ColumnInfo{"evade_y0", T::kNavigation}, s.evade_y0);
  }

  /// Resizes every column to n agents (zeroed; mode forage), the navigation ones only if asked.
  void resize(std::size_t agents, bool navigation);

  /// View for the control kernel over all agents (potential field included when sized).
  kernels::ControlView control_view();
  /// View moving the plant along its arcs with the held inputs.
  kernels::ArcView plant_view();
  /// View moving the references along their arcs (5.14).
  kernels::ArcView reference_view();
  /// View for the fused zero-order-hold substep kernel (kernels::zoh_substeps).
  kernels::ZohView zoh_view();

  /// Bytes held by the columns.
  std::size_t bytes() const;
};

}  // namespace shoal::sim
