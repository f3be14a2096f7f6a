#pragma once
// The fish-prey navigation of one step (4.8)-(4.24) and the references it hands to the controller:
// areas I-IV, edges and reunion (4.12)-(4.15), the potential field (4.19), the combination (4.24),
// the evasion trigger and line (4.25)-(4.31), and the foraging reference (5.1).
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <span>

#include "kernels/grid.hpp"
#include "kernels/isa.hpp"

namespace shoal::kernels {

/// Parameters of the fish-prey rules (Table 6.1 and docs/model.md s4-s5).
struct NavigationParams {
  double dt = 0.3;                                            ///< navigation step, s
  double r_p = 12.0;                                          ///< predator radius, m
  double spacing = 4.0;                                       ///< ideal spacing r of (4.19), m
  double reunion_range = 6.0;                                 ///< search range of (4.14), m [choice]: R
  double range = 6.0;                                         ///< communication range R, m (edges look this far)
  double alpha = 1.0, beta = 2.0, lambda = 0.5, gamma = 3.0;  ///< weights of (4.24)
  double v_max = 1.0;                                         ///< bound on |v_k|, m/s
  double food_softening = 20.0;           ///< (4.9) pull is (w^f - x) / max(|w^f - x|, this), m; 0 = unit vector
  double v_e = 1.0;                       ///< evasion speed, m/s
  double theta_c = std::numbers::pi / 2;  ///< evasion angle, rad (90 deg)
  bool predator = false;                  ///< a predator exists (else every agent is in area I)
  bool replan = true;  ///< [choice] theta_d(t) of (4.25) re-planned every step while evading (else fixed at entry)
  bool side_from_truth = true;  ///< [choice] side rule on the predator's orientation (Assumption 4), else on v^p (4.33)
  double predator_theta = 0;    ///< predator's true orientation this step, rad (used when side_from_truth)
  double exit_margin = 6.0;     ///< [choice] hysteresis: an evading agent leaves at d_p >= r_p + this, m
};

/// Columns the navigation kernel reads and writes. Reads positions and estimates of the agent
/// itself and positions of others only, so agents can be processed in any order.
struct NavigationView {
  std::span<const double> x, y, theta;      ///< poses, m, rad
  std::span<const double> wf_x, wf_y;       ///< food estimates, m
  std::span<const double> wp_x, wp_y;       ///< predator estimates, m
  std::span<const double> vp_x, vp_y;       ///< predator velocity estimates (4.33), m/s
  std::span<const double> vg_x, vg_y;       ///< group velocity estimates (4.23), m/s
  std::span<const std::int32_t> neighbors;  ///< N_k \ {k}: n_max ids per agent, -1 = none
  std::span<const std::uint8_t> count;      ///< valid ids per row
  std::size_t n_max = 6;
  GridView grid;                             ///< cell list of this step, for the reunion search
  std::span<double> v_x, v_y;                ///< in: v_{k,i} (frame of (4.13)); out: v_{k,i+1}, m/s
  std::span<double> delta_x, delta_y;        ///< out: potential field (4.19), m
  std::span<std::uint8_t> mode;              ///< in/out: Mode
  std::span<double> xd, yd, thetad, vd, wd;  ///< in/out: reference (5.14)
  std::span<double> evade_x0, evade_y0;      ///< out: anchor x(t0) of the evasion line, m
};

/// Runs the navigation of agents [begin, end) (see the header comment for the rules).
void navigation_range(const NavigationParams& p, const NavigationView& v, std::size_t begin, std::size_t end);
/// navigation_range on the copy for `isa` (kernels/isa.hpp): the AVX-512 copy, for rows of up to 8,
/// runs the potential field in lanes (potential_field_lanes) and, with a reunion no farther than
/// R, eight foraging agents of area I at a time; every copy gives the same bits.
void navigation_range_isa(SimdIsa isa, const NavigationParams& p, const NavigationView& v, std::size_t begin,
                          std::size_t end);
/// Runs navigation_range_isa (the widest copy this CPU runs) over all agents on the OpenMP team.
void navigation(const NavigationParams& p, const NavigationView& v);

/// Potential field (4.19) of agent k over its neighbour row: mean of (1 - r/|d|) d, d = x_l - x_k;
/// pairs closer than 1e-12 m have no direction and are skipped [choice]; (0, 0) with no neighbour.
void potential_field(const NavigationView& v, std::size_t k, double spacing, double& dx, double& dy);
/// potential_field in AVX-512 lanes, bitwise the same; false (nothing written) where this CPU has
/// no AVX-512 or n_max > 8.
bool potential_field_lanes(const NavigationView& v, std::size_t k, double spacing, double& dx, double& dy);

/// Reunion term v^b (4.12)-(4.15) of agent k moving along unit (fx, fy): for each edge (front, left,
/// right side with no agent within `sense` = R, m), the unit vector to the nearest agent on that
/// side within `range` (m); v^b is their mean, (0, 0) when none.
void reunion(const NavigationView& v, std::size_t k, double fx, double fy, double range, double sense, double& bx,
             double& by);

}  // namespace shoal::kernels
