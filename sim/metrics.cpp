#include "sim/metrics.hpp"

#include <atomic>
#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

#include "kernels/grid.hpp"
#include "kernels/parallel.hpp"
#include "kernels/unicycle.hpp"

namespace shoal::sim {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Union-find over agent ids that several threads may join into at once: roots always link under
// the smaller root by compare-and-swap, so no cycle can form. Only the partition is read, and the
// partition of a graph is unique, so the component count does not depend on the order of joins.
class ConcurrentSets {
 public:
  explicit ConcurrentSets(std::size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0); }
  std::int32_t find(std::int32_t a) {
    for (;;) {
      std::int32_t p = ref(a).load(std::memory_order_relaxed);
      if (p == a) return a;
      const std::int32_t g = ref(p).load(std::memory_order_relaxed);
      if (g != p) ref(a).compare_exchange_weak(p, g, std::memory_order_relaxed);  // path halving
      a = g;
    }
  }
  void join(std::int32_t a, std::int32_t b) {
    for (;;) {
      a = find(a);
      b = find(b);
      if (a == b) return;
      if (a < b) std::swap(a, b);
      std::int32_t expected = a;  // a is a root (larger id): hang it under b if it still is one
      if (ref(a).compare_exchange_strong(expected, b, std::memory_order_acq_rel)) return;
    }
  }

 private:
  std::atomic_ref<std::int32_t> ref(std::int32_t i) { return std::atomic_ref<std::int32_t>(parent_[i]); }
  std::vector<std::int32_t> parent_;
};

// Per-block partial results, combined in block order so that sums are thread-count independent.
struct Partial {
  double cx = 0, cy = 0, vx = 0, vy = 0, vsum = 0, zx2 = 0, zy2 = 0, zt2 = 0;
  double min_pred2 = kInf, min_pair2 = kInf, spacing_sum = 0;
  std::int64_t reached = 0, active = 0, forage = 0, evade = 0, captured = 0, close = 0, spacing_pairs = 0, roots = 0;
};

// Per-agent sums of agents [b, e): modes, centroid, reach, polarisation, tracking errors, predator
// distance, and the spacing error over the neighbour rows of the last navigation step.
void agent_sums(const MetricsInput& in, std::size_t b, std::size_t e, Partial& q) {
  const FleetState& s = in.s;
  const SceneParams& p = in.p;
  const double reach2 = p.food.reach_radius * p.food.reach_radius;
  const auto nb = in.neighbors;
  const std::size_t stride = nb.empty() ? 0 : nb.size() / s.n;
  const double r = p.navigation.spacing;
  for (std::size_t i = b; i < e; ++i) {
    const auto mode = static_cast<kernels::Mode>(s.mode[i]);
    if (mode == kernels::Mode::kCaptured) {
      ++q.captured;
      continue;
    }
    (mode == kernels::Mode::kEvade ? q.evade : q.forage) += 1;
    ++q.active;
    q.cx += s.x[i];
    q.cy += s.y[i];
    const double fx = s.x[i] - p.food.x, fy = s.y[i] - p.food.y;
    if (fx * fx + fy * fy <= reach2) ++q.reached;
    const double c = std::cos(s.theta[i]), sn = std::sin(s.theta[i]);
    q.vx += s.u1[i] * c;
    q.vy += s.u1[i] * sn;
    q.vsum += std::fabs(s.u1[i]);
    const kernels::TrackingError t = kernels::tracking_error({s.x[i], s.y[i], s.theta[i]}, s.xd[i], s.yd[i], s.thetad[i]);
    q.zx2 += t.zx * t.zx;
    q.zy2 += t.zy * t.zy;
    q.zt2 += t.ztheta * t.ztheta;
    if (s.predator.active) {
      const double dx = s.x[i] - s.predator.x, dy = s.y[i] - s.predator.y;
      q.min_pred2 = std::min(q.min_pred2, dx * dx + dy * dy);
    }
    // MODEL.md s9: mean | |x_l - x_k| - r | over neighbour pairs, at the current positions.
    for (std::size_t j = 0; j < stride; ++j) {
      const std::int32_t l = nb[i * stride + j];
      if (l < 0) break;
      q.spacing_sum += std::fabs(std::hypot(s.x[l] - s.x[i], s.y[l] - s.y[i]) - r);
      ++q.spacing_pairs;
    }
  }
}

// Pairs i < j of active agents closer than R, for i in [b, e): minimum distance, pairs under the
// safety distance, and joins for the components of the range-R graph.
template <class Visit>
void pairs_of(const MetricsInput& in, std::size_t b, std::size_t e, Visit&& visit) {
  const FleetState& s = in.s;
  const kernels::GridView& g = in.grid;
  const double range = in.p.navigation.range, r2 = range * range;
  const auto captured = static_cast<std::uint8_t>(kernels::Mode::kCaptured);
  for (std::size_t i = b; i < e; ++i) {
    if (s.mode[i] == captured) continue;
    if (g.ok) {
      kernels::for_each_within(g, s.x[i], s.y[i], range, [&](std::int32_t j, double, double, double d2) {
        if (static_cast<std::size_t>(j) > i && d2 < r2) visit(i, static_cast<std::size_t>(j), d2);
      });
    } else {  // no cell list (no navigation): the plain double loop
      for (std::size_t j = i + 1; j < s.n; ++j) {
        if (s.mode[j] == captured) continue;
        const double dx = s.x[j] - s.x[i], dy = s.y[j] - s.y[i], d2 = dx * dx + dy * dy;
        if (d2 < r2) visit(i, j, d2);
      }
    }
  }
}

}  // namespace

StepMetrics cpu_metrics(const MetricsInput& in) {
  const FleetState& s = in.s;
  const SceneParams& p = in.p;
  const double safety2 = p.metrics.safety_distance * p.metrics.safety_distance;
  const auto captured = static_cast<std::uint8_t>(kernels::Mode::kCaptured);

  std::vector<Partial> part(kernels::block_count(s.n));
  ConcurrentSets sets(s.n);
  kernels::for_blocks(s.n, [&](std::size_t blk, std::size_t b, std::size_t e) {
    Partial& q = part[blk];
    agent_sums(in, b, e, q);
    pairs_of(in, b, e, [&](std::size_t i, std::size_t j, double d2) {
      q.min_pair2 = std::min(q.min_pair2, d2);
      if (d2 < safety2) ++q.close;
      sets.join(static_cast<std::int32_t>(i), static_cast<std::int32_t>(j));
    });
  });
  // Roots are counted after every join has finished.
  kernels::for_blocks(s.n, [&](std::size_t blk, std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i)
      if (s.mode[i] != captured && sets.find(static_cast<std::int32_t>(i)) == static_cast<std::int32_t>(i))
        ++part[blk].roots;
  });

  Partial t;
  for (const Partial& q : part) {
    t.cx += q.cx, t.cy += q.cy, t.vx += q.vx, t.vy += q.vy, t.vsum += q.vsum;
    t.zx2 += q.zx2, t.zy2 += q.zy2, t.zt2 += q.zt2, t.spacing_sum += q.spacing_sum;
    t.min_pred2 = std::min(t.min_pred2, q.min_pred2);
    t.min_pair2 = std::min(t.min_pair2, q.min_pair2);
    t.reached += q.reached, t.active += q.active, t.forage += q.forage, t.evade += q.evade;
    t.captured += q.captured, t.close += q.close, t.spacing_pairs += q.spacing_pairs, t.roots += q.roots;
  }

  StepMetrics m;
  m.step = in.step;
  m.t = in.t;
  m.forage = t.forage;
  m.evade = t.evade;
  m.captured = t.captured;
  const double na = static_cast<double>(t.active);
  if (t.active > 0 && p.navigation.enabled) {
    m.centroid_food_dist = std::hypot(t.cx / na - p.food.x, t.cy / na - p.food.y);
    m.reach_fraction = static_cast<double>(t.reached) / static_cast<double>(s.n);
  } else {
    m.centroid_food_dist = m.reach_fraction = kNaN;
  }
  m.polarization = t.vsum > 0 ? std::hypot(t.vx, t.vy) / t.vsum : kNaN;
  m.rms_zx = t.active ? std::sqrt(t.zx2 / na) : kNaN;
  m.rms_zy = t.active ? std::sqrt(t.zy2 / na) : kNaN;
  m.rms_ztheta = t.active ? std::sqrt(t.zt2 / na) : kNaN;
  m.min_predator_dist = s.predator.active ? std::sqrt(t.min_pred2) : kNaN;
  m.captures = in.captures;
  m.spacing_error = t.spacing_pairs ? t.spacing_sum / static_cast<double>(t.spacing_pairs) : kNaN;
  m.close_pairs = t.close;
  m.components = t.roots;
  // Pairs farther than R are not visited: with none closer the minimum is "more than R", NaN.
  m.min_pair_dist = std::isfinite(t.min_pair2) ? std::sqrt(t.min_pair2) : kNaN;
  return m;
}

}  // namespace shoal::sim
