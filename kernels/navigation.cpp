#include "kernels/navigation.hpp"

#include <cmath>
#include <limits>

#include "kernels/agent_math.hpp"
#include "kernels/navigation_agent.hpp"
#include "kernels/parallel.hpp"
#include "kernels/sincos.hpp"
#include "kernels/types.hpp"

namespace shoal::kernels {
namespace {

// The scene's parameters in the common struct of kernels/navigation_agent.hpp.
NavConstants constants(const NavigationParams& p) {
  return {p.dt,     p.r_p,  p.spacing, p.reunion_range, p.range,         p.alpha,          p.beta,
          p.lambda, p.gamma, p.v_max,  p.food_softening, p.v_e,          p.theta_c,        p.predator_theta,
          p.exit_margin, p.predator ? 1 : 0, p.replan ? 1 : 0, p.side_from_truth ? 1 : 0};
}

constexpr unsigned kAllSides = 1u | 2u | 4u;  // front, left, right (nav_sides)

}  // namespace

void potential_field(const NavigationView& v, std::size_t k, double spacing, double& dx, double& dy) {
  const std::size_t c = v.count[k];
  const std::int32_t* row = v.neighbors.data() + k * v.n_max;
  double sx = 0, sy = 0;
  std::size_t used = 0;
  for (std::size_t j = 0; j < c; ++j) {
    const auto l = static_cast<std::size_t>(row[j]);
    double px, py;
    if (!nav_potential_pair(v.x[l] - v.x[k], v.y[l] - v.y[k], spacing, px, py)) continue;
    sx += px;
    sy += py;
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
      if (l != k && d2 > 0 && d2 <= sense2) covered |= static_cast<unsigned>(nav_sides(fx, fy, dx, dy));
    }
  }
  if (covered != kAllSides) {
    for_each_within(v.grid, v.x[k], v.y[k], sense, [&](std::int32_t id, double dx, double dy, double d2) {
      if (id != self && d2 > 0) covered |= static_cast<unsigned>(nav_sides(fx, fy, dx, dy));
    });
  }
  const unsigned edges = ~covered & kAllSides;
  if (edges == 0) return;
  // (4.14): on each edge, the nearest agent on that side (so not in N_k, and beyond R), by (d^2, id).
  constexpr double kInf = std::numeric_limits<double>::infinity();
  double best_d2[3] = {kInf, kInf, kInf};
  std::int32_t best_id[3] = {-1, -1, -1};
  double best_dx[3] = {0, 0, 0}, best_dy[3] = {0, 0, 0};
  for_each_within(v.grid, v.x[k], v.y[k], range, [&](std::int32_t id, double dx, double dy, double d2) {
    if (id == self || d2 <= 0) return;
    const unsigned s = static_cast<unsigned>(nav_sides(fx, fy, dx, dy)) & edges;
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
  const NavConstants c = constants(p);
  for (std::size_t k = begin; k < end; ++k) {
    if (v.mode[k] == static_cast<std::uint8_t>(Mode::kCaptured)) {
      v.v_x[k] = v.v_y[k] = v.delta_x[k] = v.delta_y[k] = 0.0;
      continue;
    }
    // The fields the rules read; the write-only ones are stored below where a.wrote says.
    NavAgent a{.x = v.x[k], .y = v.y[k], .theta = v.theta[k], .wf_x = v.wf_x[k], .wf_y = v.wf_y[k],
               .wp_x = v.wp_x[k], .wp_y = v.wp_y[k], .vp_x = v.vp_x[k], .vp_y = v.vp_y[k], .vg_x = v.vg_x[k],
               .vg_y = v.vg_y[k], .dx = 0, .dy = 0, .mode = v.mode[k], .v_x = v.v_x[k], .v_y = v.v_y[k],
               .thetad = v.thetad[k], .xd = 0, .yd = 0, .vd = 0, .wd = 0, .evade_x0 = 0, .evade_y0 = 0, .wrote = 0,
               .forage = 0, .ax = 0, .ay = 0, .fx = 0, .fy = 0};
    double dx = 0, dy = 0;  // locals: a reference into `a` would keep it in memory
    potential_field(v, k, p.spacing, dx, dy);
    v.delta_x[k] = a.dx = dx;
    v.delta_y[k] = a.dy = dy;
    // Areas and evasion (kernels/navigation_agent.hpp), the reunion term over the cell list, then
    // the combination and the reference.
    nav_begin(c, a);
    if (a.forage != 0) {
      double bx = 0, by = 0;
      reunion(v, k, a.fx, a.fy, p.reunion_range, p.range, bx, by);
      nav_end(c, bx, by, a);
    }
    v.mode[k] = static_cast<std::uint8_t>(a.mode);
    v.v_x[k] = a.v_x, v.v_y[k] = a.v_y;
    v.thetad[k] = a.thetad;
    if (a.wrote & kWroteReference) v.xd[k] = a.xd, v.yd[k] = a.yd;
    if (a.wrote & kWroteDrive) v.vd[k] = a.vd, v.wd[k] = a.wd;
    if (a.wrote & kWroteAnchor) v.evade_x0[k] = a.evade_x0, v.evade_y0[k] = a.evade_y0;
  }
}

void navigation(const NavigationParams& p, const NavigationView& v) {
  for_blocks(v.x.size(), [&](std::size_t, std::size_t b, std::size_t e) { navigation_range(p, v, b, e); });
}

}  // namespace shoal::kernels
