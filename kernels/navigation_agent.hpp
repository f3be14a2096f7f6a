#ifndef SHOAL_KERNELS_NAVIGATION_AGENT_HPP
#define SHOAL_KERNELS_NAVIGATION_AGENT_HPP
// One agent's fish-prey navigation, one source for the CPU kernel (kernels/navigation.cpp) and the
// GPU's (gpu/shaders/navigation.comp): the potential field's pair term (4.19), the evasion heading
// (4.25)-(4.31) by the side rule, the predator areas I-IV with the entry/exit hysteresis, the food
// pull (4.9), the sides of Table 4.2 in the frame of (4.12)-(4.13), the combination (4.24) and
// the foraging reference (5.1). Written in the common subset of C++ and GLSL of
// kernels/agent_math.hpp (its macros; SHOAL_PRECISE marks every double local, which GLSL needs so
// that no operation feeding a value or a comparison is contracted into an fma). What stays per
// language is the memory access: the loop over the neighbour row and the reunion search over the
// cell list (4.14), whose result does not depend on the order it visits the cells in.
//
// A step of agent k: nav_begin (areas, evasion) leaves a.forage = 1 when the agent forages, with
// its pull (ax, ay) and the unit frame (fx, fy) for the reunion search; the caller then finds the
// reunion term (bx, by) and calls nav_end. wrap_angle and sincos_poly are each language's own
// (kernels/types.hpp and kernels/sincos.hpp in C++, gpu/shaders/common.glsl in GLSL, bitwise).

#ifdef __cplusplus
#include <kernels/agent_math.hpp>
#include <kernels/sincos.hpp>
#include <kernels/types.hpp>
namespace shoal::kernels {
#endif

/// Predator speeds below this (m/s) carry no usable heading.
const double kMinPredatorSpeed = SHOAL_D(1e-9);

/// The parameters of the fish-prey rules a step uses (NavigationParams, with ints for the flags).
struct NavConstants {
  double dt, r_p, spacing, reunion_range, range, alpha, beta, lambda, gamma, v_max, food_softening;
  double v_e, theta_c, predator_theta, exit_margin;
  int predator, replan, side_from_truth;
};

/// One agent's columns as the step reads and writes them (mode: kernels::Mode as an int).
struct NavAgent {
  double x, y, theta;             // pose
  double wf_x, wf_y, wp_x, wp_y;  // food and predator estimates
  double vp_x, vp_y, vg_x, vg_y;  // predator velocity (4.33), group velocity (4.23)
  double dx, dy;                  // potential field (4.19), from the neighbour row
  int mode;                       // in/out
  double v_x, v_y;                // in: last velocity; out: v_k (4.24)
  double thetad;                  // in/out: reference heading
  double xd, yd, vd, wd;          // out where `wrote` says: reference point, speed, turn
  double evade_x0, evade_y0;      // out where `wrote` says: the evasion anchor
  int wrote;                      // out: kWroteReference | kWroteDrive | kWroteAnchor
  int forage;                     // nav_begin: 1 = go on with the reunion term and nav_end
  double ax, ay, fx, fy;          // nav_begin -> nav_end: the pull, the reunion frame
};

/// Bits of NavAgent::wrote: which of the write-only fields the step set (the others keep the
/// column's value, so a driver stores only these and need not load them).
const int kWroteReference = 1;  // xd, yd
const int kWroteDrive = 2;      // vd, wd
const int kWroteAnchor = 4;     // evade_x0, evade_y0

/// Unit vector of (x, y), or (0, 0) for a vector too short to have a direction.
SHOAL_FN void nav_unit(double x, double y, SHOAL_OUT(double) ux, SHOAL_OUT(double) uy) {
  SHOAL_PRECISE double n = SHOAL_SQRT_FN(x * x + y * y);
  if (n > SHOAL_D(1e-12)) {
    SHOAL_PRECISE double a = x / n;
    SHOAL_PRECISE double b = y / n;
    ux = a;
    uy = b;
  } else {
    ux = SHOAL_D(0.0);
    uy = SHOAL_D(0.0);
  }
}

/// Sides of Table 4.2 of the offset (dx, dy) in the frame of the unit heading (fx, fy):
/// W(v)^T (dx, dy) of (4.12)-(4.13) = (fx dx + fy dy, -fy dx + fx dy); bit 1 front (first
/// coordinate > 0), 2 left (second > 0), 4 right (second < 0).
SHOAL_FN int nav_sides(double fx, double fy, double dx, double dy) {
  SHOAL_PRECISE double l0 = fx * dx + fy * dy;
  SHOAL_PRECISE double l1 = -fy * dx + fx * dy;
  return (l0 > SHOAL_D(0.0) ? 1 : 0) | (l1 > SHOAL_D(0.0) ? 2 : 0) | (l1 < SHOAL_D(0.0) ? 4 : 0);
}

/// The pull (1 - r/|e|) e of one neighbour at offset e = x_l - x_k (4.19) into (px, py); false
/// (and no pull) for coincident agents [choice: no direction to push along].
SHOAL_FN bool nav_potential_pair(double ex, double ey, double spacing, SHOAL_OUT(double) px, SHOAL_OUT(double) py) {
  SHOAL_PRECISE double d = SHOAL_SQRT_FN(ex * ex + ey * ey);
  if (d < SHOAL_D(1e-12)) {
    px = SHOAL_D(0.0);
    py = SHOAL_D(0.0);
    return false;
  }
  SHOAL_PRECISE double f = SHOAL_D(1.0) - spacing / d;  // attract beyond r, repel inside r
  SHOAL_PRECISE double a = f * ex;
  SHOAL_PRECISE double b = f * ey;
  px = a;
  py = b;
  return true;
}

/// Escape heading theta_d (rad) for an agent at (ax, ay) and a predator estimated at (px, py)
/// moving with velocity (vx, vy): theta_p - theta_c if the agent is to the right of the
/// predator's line of travel, theta_p + theta_c if to the left (sign of heading x (agent -
/// predator)). Without a usable velocity the predator is taken to head straight at the agent, which
/// is row 2 of table 4.3: theta_p + theta_c.
SHOAL_FN double evasion_heading(double ax, double ay, double px, double py, double vx, double vy, double theta_c) {
  SHOAL_PRECISE double rx = ax - px;
  SHOAL_PRECISE double ry = ay - py;
  SHOAL_PRECISE double speed = hypot_poly(vx, vy);
  if (speed < kMinPredatorSpeed) {
    SHOAL_PRECISE double away = atan2_poly(ry, rx) + theta_c;
    return wrap_angle(away);
  }
  SHOAL_PRECISE double theta_p = atan2_poly(vy, vx);
  SHOAL_PRECISE double cross = vx * ry - vy * rx;  // > 0: agent left of the predator's travel
  SHOAL_PRECISE double h = cross < SHOAL_D(0.0) ? theta_p - theta_c : theta_p + theta_c;
  return wrap_angle(h);
}

/// The step of a non-captured agent up to the reunion term: area IV (evasion along a straight
/// line, entered at d_p < r_p, left at d_p >= r_p + margin [choice]) sets the evasion reference and
/// velocity and a.forage = 0; otherwise the agent forages again if it was evading, and a.forage
/// = 1 with the pull of areas I-III in (a.ax, a.ay) and the reunion frame (a.fx, a.fy).
SHOAL_FN void nav_begin(SHOAL_IN(NavConstants) p, SHOAL_INOUT(NavAgent) a) {
  // Distance to the predator as this agent estimates it.
  SHOAL_PRECISE double rpx = a.x - a.wp_x;
  SHOAL_PRECISE double rpy = a.y - a.wp_y;
  SHOAL_PRECISE double d_p = p.predator != 0 ? SHOAL_SQRT_FN(rpx * rpx + rpy * rpy) : SHOAL_D(0.0);  // unused without
  const bool evading = a.mode == 1;
  SHOAL_PRECISE double exit_at = p.r_p + p.exit_margin;
  a.forage = 0;
  a.wrote = 0;
  if (p.predator != 0 && (d_p < p.r_p || (evading && d_p < exit_at))) {
    // The predator's heading for the side rule: its true orientation (Assumption 4) [choice], or
    // the agent's estimate (4.33).
    SHOAL_PRECISE double pvx = a.vp_x;
    SHOAL_PRECISE double pvy = a.vp_y;
    if (p.side_from_truth != 0) sincos_poly(p.predator_theta, pvy, pvx);
    if (!evading) {
      // Area IV: evasion along a straight line (4.25)-(4.26) from where the danger was first
      // sensed. A re-entry after leaving picks a new line [choice].
      a.mode = 1;
      a.evade_x0 = a.x;
      a.evade_y0 = a.y;
      a.xd = a.x;
      a.yd = a.y;
      a.thetad = evasion_heading(a.x, a.y, a.wp_x, a.wp_y, pvx, pvy, p.theta_c);
      a.vd = p.v_e;
      a.wd = SHOAL_D(0.0);
      a.wrote = kWroteReference | kWroteDrive | kWroteAnchor;
    } else if (p.replan != 0) {
      // [choice] theta_d(t) re-planned every navigation step while evading; the reference goes
      // on from its current point along the new heading.
      a.thetad = evasion_heading(a.x, a.y, a.wp_x, a.wp_y, pvx, pvy, p.theta_c);
    }
    // Its velocity, as the neighbours' group-velocity estimate (4.23) sees it [choice].
    SHOAL_PRECISE double sth, cth;
    sincos_poly(a.thetad, sth, cth);
    SHOAL_PRECISE double evx = p.v_e * cth;
    SHOAL_PRECISE double evy = p.v_e * sth;
    a.v_x = evx;
    a.v_y = evy;
    return;
  }
  if (evading) {
    // [choice] out of danger: forage again, the reference restarting at the pose.
    a.mode = 0;
    a.xd = a.x;
    a.yd = a.y;
    a.thetad = a.theta;
    a.wrote = kWroteReference;
  }
  // Areas I-III (4.9)-(4.11).
  SHOAL_PRECISE double ax = SHOAL_D(0.0);
  SHOAL_PRECISE double ay = SHOAL_D(0.0);
  SHOAL_PRECISE double two_rp = SHOAL_D(2.0) * p.r_p;
  if (p.predator == 0 || d_p > two_rp) {
    // (4.9), softened within food_softening of the food [choice]: the unit vector's constant pull
    // into one point packs the arrived fleet far tighter than r (and is singular at the food).
    SHOAL_PRECISE double fx = a.wf_x - a.x;
    SHOAL_PRECISE double fy = a.wf_y - a.y;
    SHOAL_PRECISE double len = SHOAL_SQRT_FN(fx * fx + fy * fy);
    SHOAL_PRECISE double scale = len < p.food_softening ? p.food_softening : len;  // std::max
    if (scale > SHOAL_D(1e-12)) {
      ax = fx / scale;
      ay = fy / scale;
    }
  } else {
    // Area III: the predator moves away; swim against its velocity. (Area II, advancing: 0.)
    SHOAL_PRECISE double dot = a.vp_x * rpx + a.vp_y * rpy;
    if (dot <= SHOAL_D(0.0)) nav_unit(-a.vp_x, -a.vp_y, ax, ay);
  }
  a.ax = ax;
  a.ay = ay;
  // Edges and reunion in the frame of the current velocity, or of the heading while the agent has
  // no velocity yet [choice].
  SHOAL_PRECISE double fx, fy;
  nav_unit(a.v_x, a.v_y, fx, fy);
  if (fx == SHOAL_D(0.0) && fy == SHOAL_D(0.0)) sincos_poly(a.theta, fy, fx);
  a.fx = fx;
  a.fy = fy;
  a.forage = 1;
}

/// The foraging agent's velocity (4.24), with the switch I = 0 when the pull and the reunion term
/// (bx, by) both vanish, bounded by v_max, and its reference (5.1) [choice]: V_d = |v_k|,
/// theta_d = atan2(v_k), and w_d turning the reference from its old heading over the step.
SHOAL_FN void nav_end(SHOAL_IN(NavConstants) p, double bx, double by, SHOAL_INOUT(NavAgent) a) {
  SHOAL_PRECISE const double li =
      (a.ax != SHOAL_D(0.0) || a.ay != SHOAL_D(0.0) || bx != SHOAL_D(0.0) || by != SHOAL_D(0.0)) ? p.lambda
                                                                                                 : SHOAL_D(0.0);
  SHOAL_PRECISE double vx = li * (p.alpha * a.ax + p.beta * bx) + (SHOAL_D(1.0) - li) * a.vg_x + p.gamma * a.dx;
  SHOAL_PRECISE double vy = li * (p.alpha * a.ay + p.beta * by) + (SHOAL_D(1.0) - li) * a.vg_y + p.gamma * a.dy;
  SHOAL_PRECISE double speed = SHOAL_SQRT_FN(vx * vx + vy * vy);
  if (speed > p.v_max) {
    SHOAL_PRECISE double s = p.v_max / speed;
    vx = vx * s;
    vy = vy * s;
  }
  a.v_x = vx;
  a.v_y = vy;
  SHOAL_PRECISE double vd = p.v_max < speed ? p.v_max : speed;  // std::min(speed, v_max)
  SHOAL_PRECISE double th_new = vd > SHOAL_D(1e-12) ? atan2_poly(vy, vx) : a.thetad;
  SHOAL_PRECISE double turn = wrap_angle(th_new - a.thetad);
  SHOAL_PRECISE double wd = turn / p.dt;
  a.vd = vd;
  a.wd = wd;
  a.wrote = a.wrote | kWroteDrive;
}

#ifdef __cplusplus
}  // namespace shoal::kernels
#endif

#endif  // SHOAL_KERNELS_NAVIGATION_AGENT_HPP
