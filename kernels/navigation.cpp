#include "kernels/navigation.hpp"

#include <cmath>
#include <limits>

#include "kernels/agent_math.hpp"
#include "kernels/evasion.hpp"
#include "kernels/parallel.hpp"
#include "kernels/sincos.hpp"
#include "kernels/types.hpp"

namespace shoal::kernels {
namespace {

// Unit vector of (x, y), or (0, 0) for a vector too short to have a direction.
inline void unit(double x, double y, double& ux, double& uy) {
  const double n = std::sqrt(x * x + y * y);
  if (n > 1e-12) {
    ux = x / n;
    uy = y / n;
  } else {
    ux = uy = 0.0;
  }
}

// Sides of Table 4.2: x^k_l = W(v)^T (x_l - x_k) (4.12) with the rotation W(v) of (4.13) for the
// unit heading (fx, fy); first coordinate > 0 in front, second > 0 left, < 0 right.
enum Side : unsigned { kFront = 1, kLeft = 2, kRight = 4 };
// Written out (W^T d = (fx dx + fy dy, -fy dx + fx dy)) as gpu/shaders/navigation.comp has it.
inline unsigned sides_of(double fx, double fy, double dx, double dy) {
  const double l0 = fx * dx + fy * dy;
  const double l1 = -fy * dx + fx * dy;
  return (l0 > 0 ? kFront : 0u) | (l1 > 0 ? kLeft : 0u) | (l1 < 0 ? kRight : 0u);
}

}  // namespace

void potential_field(const NavigationView& v, std::size_t k, double spacing, double& dx, double& dy) {
  const std::size_t c = v.count[k];
  const std::int32_t* row = v.neighbors.data() + k * v.n_max;
  double sx = 0, sy = 0;
  std::size_t used = 0;
  for (std::size_t j = 0; j < c; ++j) {
    const auto l = static_cast<std::size_t>(row[j]);
    const double ex = v.x[l] - v.x[k], ey = v.y[l] - v.y[k];
    const double d = std::sqrt(ex * ex + ey * ey);
    if (d < 1e-12) continue;  // [choice] coincident agents: no direction to push along
    const double f = 1.0 - spacing / d;  // (4.19): attract beyond r, repel inside r
    sx += f * ex;
    sy += f * ey;
    ++used;
  }
  // The thesis divides by |N_k| - 1, the number of others in N_k (here: those with a direction).
  dx = used ? sx / static_cast<double>(used) : 0.0;
  dy = used ? sy / static_cast<double>(used) : 0.0;
}

void reunion(const NavigationView& v, std::size_t k, double fx, double fy, double range, double sense, double& bx,
             double& by) {
  bx = by = 0.0;
  if (range <= 0) return;
  // Edges (Table 4.2) [choice, ours]: k is on its front / left / right edge when no agent within
  // the communication range R lies on that side. Counting only the n_max agents of N_k would
  // make agents in a dense group (more than n_max within R) "edges" towards group mates they
  // merely do not combine with, and the reunion pull (weight lambda beta = 1 m/s) would then
  // compress the group instead of reuniting fragments.
  const auto self = static_cast<std::int32_t>(k);
  unsigned covered = 0;
  // The rows of N_k are agents of this grid within R (MODEL.md s3), so their sides are a subset of
  // what the range-R visit below finds: when they already cover all three sides, k has no edge and
  // the visit (3 x 3 cells, about 20 candidates) cannot change that. Same dx, dy, d2 expressions
  // as for_each_within (positions are those the grid copied), so the test is the visit's own.
  const double sense2 = sense * sense;
  {
    const std::size_t c = v.count[k];
    const std::int32_t* row = v.neighbors.data() + k * v.n_max;
    const double xk = v.x[k], yk = v.y[k];
    for (std::size_t j = 0; j < c; ++j) {
      const auto l = static_cast<std::size_t>(row[j]);
      const double dx = v.x[l] - xk, dy = v.y[l] - yk;
      const double d2 = dx * dx + dy * dy;
      if (l != k && d2 > 0 && d2 <= sense2) covered |= sides_of(fx, fy, dx, dy);
    }
  }
  if (covered != (kFront | kLeft | kRight)) {
    for_each_within(v.grid, v.x[k], v.y[k], sense, [&](std::int32_t id, double dx, double dy, double d2) {
      if (id != self && d2 > 0) covered |= sides_of(fx, fy, dx, dy);
    });
  }
  const unsigned edges = ~covered & (kFront | kLeft | kRight);
  if (edges == 0) return;
  // (4.14): on each edge, the nearest agent on that side (so not in N_k, and beyond R), by (d^2, id).
  constexpr double kInf = std::numeric_limits<double>::infinity();
  double best_d2[3] = {kInf, kInf, kInf};
  std::int32_t best_id[3] = {-1, -1, -1};
  double best_dx[3] = {0, 0, 0}, best_dy[3] = {0, 0, 0};
  for_each_within(v.grid, v.x[k], v.y[k], range, [&](std::int32_t id, double dx, double dy, double d2) {
    if (id == self || d2 <= 0) return;
    const unsigned s = sides_of(fx, fy, dx, dy) & edges;
    for (int b = 0; b < 3; ++b) {
      if (!(s & (1u << b))) continue;
      if (d2 < best_d2[b] || (d2 == best_d2[b] && id < best_id[b])) {
        best_d2[b] = d2;
        best_id[b] = id;
        best_dx[b] = dx;
        best_dy[b] = dy;
      }
    }
  });
  // (4.15): v^b is the mean of the unit vectors found.
  int found = 0;
  for (int b = 0; b < 3; ++b) {
    if (best_id[b] < 0) continue;
    const double d = std::sqrt(best_d2[b]);
    bx += best_dx[b] / d;
    by += best_dy[b] / d;
    ++found;
  }
  if (found) {
    bx /= found;
    by /= found;
  }
}

void navigation_range(const NavigationParams& p, const NavigationView& v, std::size_t begin, std::size_t end) {
  const auto kForage = static_cast<std::uint8_t>(Mode::kForage);
  const auto kEvade = static_cast<std::uint8_t>(Mode::kEvade);
  for (std::size_t k = begin; k < end; ++k) {
    if (v.mode[k] == static_cast<std::uint8_t>(Mode::kCaptured)) {
      v.v_x[k] = v.v_y[k] = v.delta_x[k] = v.delta_y[k] = 0.0;
      continue;
    }
    const double xk = v.x[k], yk = v.y[k];
    double dx = 0, dy = 0;
    potential_field(v, k, p.spacing, dx, dy);
    v.delta_x[k] = dx;
    v.delta_y[k] = dy;

    // Distance to the predator as this agent estimates it.
    const double rpx = xk - v.wp_x[k], rpy = yk - v.wp_y[k];
    const double d_p = p.predator ? std::sqrt(rpx * rpx + rpy * rpy) : std::numeric_limits<double>::infinity();

    // Area IV with hysteresis [choice]: an agent enters at d_p < r_p and leaves at d_p >= r_p + margin.
    const bool evading = v.mode[k] == kEvade;
    if (d_p < p.r_p || (evading && d_p < p.r_p + p.exit_margin)) {
      // The predator's heading for the side rule: its true orientation (Assumption 4) [choice], or
      // the estimate (4.33) from the agent's own predator estimates.
      double pvx = v.vp_x[k], pvy = v.vp_y[k];
      if (p.side_from_truth) {
        sincos_poly(p.predator_theta, pvy, pvx);
      }
      if (!evading) {
        // Area IV: evasion along a straight line (4.25)-(4.26) from the position where the danger
        // was first sensed. A re-entry after leaving picks a new line [choice].
        v.mode[k] = kEvade;
        v.evade_x0[k] = xk;
        v.evade_y0[k] = yk;
        v.xd[k] = xk;
        v.yd[k] = yk;
        v.thetad[k] = evasion_heading(xk, yk, v.wp_x[k], v.wp_y[k], pvx, pvy, p.theta_c);
        v.vd[k] = p.v_e;
        v.wd[k] = 0.0;
      } else if (p.replan) {
        // [choice] theta_d(t): the heading is re-planned every navigation step while evading; the
        // reference carries on from its current point (xd, yd) along the new heading.
        v.thetad[k] = evasion_heading(xk, yk, v.wp_x[k], v.wp_y[k], pvx, pvy, p.theta_c);
      }
      // Its velocity, as the neighbours' group-velocity estimate (4.23) sees it [choice].
      double sth, cth;
      sincos_poly(v.thetad[k], sth, cth);
      v.v_x[k] = p.v_e * cth;
      v.v_y[k] = p.v_e * sth;
      continue;
    }
    if (evading) {
      // [choice, MODEL.md s5] out of danger: forage again, the reference restarting at the pose.
      v.mode[k] = kForage;
      v.xd[k] = xk;
      v.yd[k] = yk;
      v.thetad[k] = v.theta[k];
    }

    // Areas I-III (4.9)-(4.11).
    double ax = 0, ay = 0;
    if (d_p > 2.0 * p.r_p) {
      // (4.9), softened [choice] within food_softening of the food: the unit vector's constant pull
      // into one point packs the arrived fleet far tighter than r (and is singular at the food).
      const double fx = v.wf_x[k] - xk, fy = v.wf_y[k] - yk;
      const double scale = std::max(std::sqrt(fx * fx + fy * fy), p.food_softening);
      if (scale > 1e-12) {
        ax = fx / scale;
        ay = fy / scale;
      }
    } else if (v.vp_x[k] * rpx + v.vp_y[k] * rpy <= 0) {
      // Area III: the predator moves away; swim against its velocity. (Area II, advancing: 0.)
      unit(-v.vp_x[k], -v.vp_y[k], ax, ay);
    }
    // Edges and reunion (4.12)-(4.15) in the frame of the current velocity, or of the heading
    // while the agent has no velocity yet [choice].
    double fx = 0, fy = 0;
    unit(v.v_x[k], v.v_y[k], fx, fy);
    if (fx == 0 && fy == 0) {
      sincos_poly(v.theta[k], fy, fx);
    }
    double bx = 0, by = 0;
    reunion(v, k, fx, fy, p.reunion_range, p.range, bx, by);

    // (4.24) with the switch I = 0 when v^a and v^b both vanish, then |v| <= v_max.
    const double li = (ax != 0 || ay != 0 || bx != 0 || by != 0) ? p.lambda : 0.0;
    double vx = li * (p.alpha * ax + p.beta * bx) + (1.0 - li) * v.vg_x[k] + p.gamma * dx;
    double vy = li * (p.alpha * ay + p.beta * by) + (1.0 - li) * v.vg_y[k] + p.gamma * dy;
    const double speed = std::sqrt(vx * vx + vy * vy);
    if (speed > p.v_max) {
      vx *= p.v_max / speed;
      vy *= p.v_max / speed;
    }
    v.v_x[k] = vx;
    v.v_y[k] = vy;

    // Foraging reference (5.1) [choice, MODEL.md s7]: V_d = |v_k|, theta_d = atan2(v_k), and
    // w_d turns the reference from its old heading to the new one over this step.
    const double vd = std::min(speed, p.v_max);
    const double th_new = vd > 1e-12 ? atan2_poly(vy, vx) : v.thetad[k];
    v.vd[k] = vd;
    v.wd[k] = wrap_angle(th_new - v.thetad[k]) / p.dt;
  }
}

void navigation(const NavigationParams& p, const NavigationView& v) {
  for_blocks(v.x.size(), [&](std::size_t, std::size_t b, std::size_t e) { navigation_range(p, v, b, e); });
}

}  // namespace shoal::kernels
