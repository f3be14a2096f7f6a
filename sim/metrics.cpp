#include "sim/metrics.hpp"

#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

#include "kernels/grid.hpp"
#include "kernels/unicycle.hpp"

namespace shoal::sim {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Union-find with path halving, for the components of the range-R graph.
struct DisjointSets {
  std::vector<std::int64_t> parent;
  explicit DisjointSets(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  std::int64_t find(std::int64_t a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  }
  void join(std::int64_t a, std::int64_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

// Calls f(i, j, d2) for every pair i < j of active agents closer than `range`: through the cell
// list when the simulation has one, else by the plain double loop (small fleets).
template <class F>
void for_each_pair_within(Simulation& sim, double range, F&& f) {
  const FleetState& s = sim.state();
  const auto captured = static_cast<std::uint8_t>(kernels::Mode::kCaptured);
  const kernels::GridView g = sim.current_grid();
  if (g.ok) {
    for (std::size_t i = 0; i < s.n; ++i) {
      if (s.mode[i] == captured) continue;
      kernels::for_each_within(g, s.x[i], s.y[i], range, [&](std::int32_t j, double, double, double d2) {
        if (static_cast<std::size_t>(j) > i && d2 < range * range) f(i, static_cast<std::size_t>(j), d2);
      });
    }
    return;
  }
  const double r2 = range * range;
  for (std::size_t i = 0; i < s.n; ++i) {
    if (s.mode[i] == captured) continue;
    for (std::size_t j = i + 1; j < s.n; ++j) {
      if (s.mode[j] == captured) continue;
      const double dx = s.x[j] - s.x[i], dy = s.y[j] - s.y[i], d2 = dx * dx + dy * dy;
      if (d2 < r2) f(i, j, d2);
    }
  }
}

// Mean | |x_l - x_k| - r | over the neighbour pairs of the last navigation step, at the current
// positions (MODEL.md s9); NaN without neighbour lists or pairs.
double spacing_error(const Simulation& sim) {
  const FleetState& s = sim.state();
  const auto nb = sim.neighbors();
  if (nb.empty()) return kNaN;
  const std::size_t stride = nb.size() / s.n;
  const double r = sim.scene().params.navigation.spacing;
  double sum = 0;
  std::int64_t pairs = 0;
  for (std::size_t i = 0; i < s.n; ++i) {
    for (std::size_t j = 0; j < stride; ++j) {
      const std::int32_t l = nb[i * stride + j];
      if (l < 0) break;
      sum += std::fabs(std::hypot(s.x[l] - s.x[i], s.y[l] - s.y[i]) - r);
      ++pairs;
    }
  }
  return pairs ? sum / static_cast<double>(pairs) : kNaN;
}

// Pair metrics over all pairs closer than `range` among active agents: minimum distance, pairs
// under the safety distance, and connected components.
void pair_metrics(Simulation& sim, StepMetrics& m) {
  const FleetState& s = sim.state();
  const SceneParams& p = sim.scene().params;
  const double range = p.navigation.range;
  const double safety2 = p.metrics.safety_distance * p.metrics.safety_distance;
  double min2 = std::numeric_limits<double>::infinity();
  std::int64_t close = 0;
  DisjointSets sets(s.n);
  for_each_pair_within(sim, range, [&](std::size_t i, std::size_t j, double d2) {
    min2 = std::min(min2, d2);
    if (d2 < safety2) ++close;
    sets.join(static_cast<std::int64_t>(i), static_cast<std::int64_t>(j));
  });
  std::int64_t comps = 0;
  for (std::size_t i = 0; i < s.n; ++i)
    if (s.mode[i] != static_cast<std::uint8_t>(kernels::Mode::kCaptured) && sets.find(static_cast<std::int64_t>(i)) == static_cast<std::int64_t>(i))
      ++comps;
  m.components = comps;
  m.close_pairs = close;
  // Pairs farther than R are not visited: the minimum is then "more than R" and reported as NaN.
  m.min_pair_dist = std::isfinite(min2) ? std::sqrt(min2) : kNaN;
}

}  // namespace

StepMetrics compute_metrics(Simulation& sim) {
  const FleetState& s = sim.state();
  const SceneParams& p = sim.scene().params;
  StepMetrics m;
  m.step = sim.step_index();
  m.t = sim.time();
  double cx = 0, cy = 0, vx = 0, vy = 0, vsum = 0, zx2 = 0, zy2 = 0, zt2 = 0;
  double min_pred2 = std::numeric_limits<double>::infinity();
  std::int64_t reached = 0, active = 0;
  const double reach2 = p.food.reach_radius * p.food.reach_radius;
  for (std::size_t i = 0; i < s.n; ++i) {
    const auto mode = static_cast<kernels::Mode>(s.mode[i]);
    if (mode == kernels::Mode::kCaptured) {
      ++m.captured;
      continue;
    }
    (mode == kernels::Mode::kEvade ? m.evade : m.forage) += 1;
    ++active;
    cx += s.x[i];
    cy += s.y[i];
    const double fx = s.x[i] - p.food.x, fy = s.y[i] - p.food.y;
    if (fx * fx + fy * fy <= reach2) ++reached;
    const double c = std::cos(s.theta[i]), sn = std::sin(s.theta[i]);
    vx += s.u1[i] * c;
    vy += s.u1[i] * sn;
    vsum += std::fabs(s.u1[i]);
    const kernels::TrackingError e = kernels::tracking_error({s.x[i], s.y[i], s.theta[i]}, s.xd[i], s.yd[i], s.thetad[i]);
    zx2 += e.zx * e.zx;
    zy2 += e.zy * e.zy;
    zt2 += e.ztheta * e.ztheta;
    if (s.predator.active) {
      const double dx = s.x[i] - s.predator.x, dy = s.y[i] - s.predator.y;
      min_pred2 = std::min(min_pred2, dx * dx + dy * dy);
    }
  }
  const double na = static_cast<double>(active);
  if (active > 0 && p.navigation.enabled) {
    m.centroid_food_dist = std::hypot(cx / na - p.food.x, cy / na - p.food.y);
    m.reach_fraction = static_cast<double>(reached) / static_cast<double>(s.n);
  } else {
    m.centroid_food_dist = m.reach_fraction = kNaN;
  }
  m.polarization = vsum > 0 ? std::hypot(vx, vy) / vsum : kNaN;
  m.rms_zx = active ? std::sqrt(zx2 / na) : kNaN;
  m.rms_zy = active ? std::sqrt(zy2 / na) : kNaN;
  m.rms_ztheta = active ? std::sqrt(zt2 / na) : kNaN;
  m.min_predator_dist = s.predator.active ? std::sqrt(min_pred2) : kNaN;
  m.captures = sim.captures();
  m.spacing_error = spacing_error(sim);
  if (s.n > 1) {
    pair_metrics(sim, m);
  } else {
    m.min_pair_dist = kNaN;
    m.components = active;
  }
  return m;
}

}  // namespace shoal::sim
