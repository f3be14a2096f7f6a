#include "sim/initial_state.hpp"

#include <cmath>
#include <numbers>

#include "kernels/random.hpp"
#include "kernels/unicycle.hpp"

namespace shoal::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

}  // namespace

void initialize_fleet(const SceneParams& p, FleetState& s) {
  const bool nav = p.navigation.enabled;
  if (p.fleet.layout == Layout::kList) {
    s.resize(p.agents.size(), nav);
    for (std::size_t i = 0; i < p.agents.size(); ++i) {
      const AgentInit& a = p.agents[i];
      s.x[i] = a.x;
      s.y[i] = a.y;
      s.theta[i] = kernels::wrap_angle(a.theta_deg * kDeg);
      s.xd[i] = a.ref_x;
      s.yd[i] = a.ref_y;
      s.thetad[i] = kernels::wrap_angle(a.ref_theta_deg * kDeg);
      s.vd[i] = a.ref_v;
      s.wd[i] = a.ref_w;
      // [choice] the FL extension state x3 = u1 (5.3) starts at the reference speed: the UAV is
      // already flying, as in s6.1; a zero start is singular and is reported as such.
      s.x3[i] = a.ref_v;
      // Without navigation an agent tracks its given line with the evasion law (5.12), as in s6.1.
      s.mode[i] = static_cast<std::uint8_t>(nav ? kernels::Mode::kForage : kernels::Mode::kEvade);
    }
  } else {
    // [choice, docs/model.md s8] a square lattice of spacing fleet.spacing from the origin corner, with
    // a seeded uniform jitter of half-width fleet.jitter.
    const auto n = static_cast<std::size_t>(p.fleet.count);
    s.resize(n, nav);
    const auto side = static_cast<std::size_t>(std::ceil(std::sqrt(static_cast<double>(n))));
    const double heading = kernels::wrap_angle(p.fleet.heading_deg * kDeg);
    const auto seed = static_cast<std::uint64_t>(p.scene.seed);
    for (std::size_t i = 0; i < n; ++i) {
      const double jx = kernels::uniform01(kernels::random_bits(seed, i, 0, kernels::Stream::kLayoutJitter, 0));
      const double jy = kernels::uniform01(kernels::random_bits(seed, i, 0, kernels::Stream::kLayoutJitter, 1));
      s.x[i] = p.fleet.origin_x + static_cast<double>(i % side) * p.fleet.spacing + (2.0 * jx - 1.0) * p.fleet.jitter;
      s.y[i] = p.fleet.origin_y + static_cast<double>(i / side) * p.fleet.spacing + (2.0 * jy - 1.0) * p.fleet.jitter;
      s.theta[i] = heading;
      s.xd[i] = s.x[i];
      s.yd[i] = s.y[i];
      s.thetad[i] = heading;
      s.mode[i] = static_cast<std::uint8_t>(kernels::Mode::kForage);
    }
  }
  if (nav) {
    for (std::size_t i = 0; i < s.n; ++i) {
      // Table 6.1: the initial estimates are the true positions.
      s.wf_x[i] = p.food.x;
      s.wf_y[i] = p.food.y;
      s.wp_x[i] = s.wp_prev_x[i] = p.predator.x;
      s.wp_y[i] = s.wp_prev_y[i] = p.predator.y;
    }
  }
  s.predator = {};
  if (p.predator.enabled) {
    PredatorState& q = s.predator;
    q.active = true;
    q.x = q.xd = p.predator.x;
    q.y = q.yd = p.predator.y;
    q.theta = q.thetad = kernels::wrap_angle(p.predator.theta_deg * kDeg);
    // Without navigation (s6.1, Fig. 6.1) it flies past: straight on, at c v_max [choice].
    if (!p.navigation.enabled) q.vd = p.predator.speed_factor * p.navigation.v_max;
  }
}

}  // namespace shoal::sim
