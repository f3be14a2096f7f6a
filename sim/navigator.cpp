#include "sim/navigator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "kernels/neighbors.hpp"
#include "kernels/parallel.hpp"

namespace shoal::sim {

Navigator::Navigator(const SceneParams& p, std::size_t n) : p_(p), grid_(n) {
  weights_ = p.navigation.weights;
  nav_.dt = p.scene.dt;
  nav_.r_p = p.navigation.r_p;
  nav_.spacing = p.navigation.spacing;
  nav_.reunion_range = p.navigation.reunion_range;
  nav_.range = p.navigation.range;
  nav_.alpha = p.navigation.alpha;
  nav_.beta = p.navigation.beta;
  nav_.lambda = p.navigation.lambda;
  nav_.gamma = p.navigation.gamma;
  nav_.v_max = p.navigation.v_max;
  nav_.food_softening = p.navigation.food_softening;
  nav_.v_e = p.evasion.speed;
  nav_.theta_c = p.evasion.theta_c_deg * std::numbers::pi / 180.0;
  nav_.predator = p.predator.enabled;
  neighbors_.assign(n * static_cast<std::size_t>(p.navigation.n_max), -1);
  count_.assign(n, 0);
  active_.assign(n, 1);
  psi_x_.assign(n, 0.0);
  psi_y_.assign(n, 0.0);
  const std::size_t m = p.predator.enabled ? n : 0;
  vp_x_.assign(m, 0.0);
  vp_y_.assign(m, 0.0);
}

std::size_t Navigator::bytes() const {
  return grid_.bytes() + neighbors_.capacity() * 4 + count_.capacity() + active_.capacity() +
         (psi_x_.capacity() + psi_y_.capacity() + vp_x_.capacity() + vp_y_.capacity()) * sizeof(double);
}

void Navigator::restore(std::span<const std::int32_t> neighbors, std::span<const std::uint8_t> counts) {
  std::copy(neighbors.begin(), neighbors.end(), neighbors_.begin());
  std::copy(counts.begin(), counts.end(), count_.begin());
}

void Navigator::diffuse(FleetState& s, std::int64_t step, const kernels::SensingParams& sp, Column<double>& wx,
                        Column<double>& wy) {
  kernels::SensingParams q = sp;
  q.step = static_cast<std::uint64_t>(step);
  kernels::adapt(q, {s.x, s.y, wx, wy, active_, psi_x_, psi_y_});
  kernels::combine(weights_, {neighbors_, count_, static_cast<std::size_t>(p_.navigation.n_max), active_, psi_x_,
                              psi_y_, wx, wy});
}

void Navigator::navigate(FleetState& s, std::int64_t step, std::int64_t& captures) {
  const std::size_t n = s.n;
  const auto n_max = static_cast<std::size_t>(p_.navigation.n_max);
  const auto captured = static_cast<std::uint8_t>(kernels::Mode::kCaptured);
  for (std::size_t i = 0; i < n; ++i) active_[i] = s.mode[i] != captured;

  // 1. Cell list and neighbourhoods N_k (MODEL.md s3), ordered by (distance, id).
  const kernels::GridView g = grid_.build(p_.navigation.range, s.x, s.y, active_);
  kernels::neighbors({p_.navigation.range, n_max}, g, {neighbors_, count_, s.flags});

  // 2. Sensing and ATC diffusion (4.4)-(4.7) of the food estimate, then of the predator's.
  const auto seed = static_cast<std::uint64_t>(p_.scene.seed);
  kernels::SensingParams food{seed, 0, kernels::Stream::kFoodDirection, kernels::Stream::kFoodDistance,
                              p_.sensing.noise_u, p_.sensing.noise_d, p_.navigation.mu, p_.food.x, p_.food.y};
  diffuse(s, step, food, s.wf_x, s.wf_y);
  if (s.predator.active) {
    s.wp_prev_x = s.wp_x;
    s.wp_prev_y = s.wp_y;
    kernels::SensingParams pred{seed, 0, kernels::Stream::kPredatorDirection, kernels::Stream::kPredatorDistance,
                                p_.sensing.noise_u, p_.sensing.noise_d, p_.navigation.mu, s.predator.x, s.predator.y};
    diffuse(s, step, pred, s.wp_x, s.wp_y);
    // (4.33): predator velocity from the change of the estimate.
    const double inv_dt = 1.0 / p_.scene.dt;
    kernels::for_blocks(n, [&](std::size_t, std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) {
        vp_x_[i] = (s.wp_x[i] - s.wp_prev_x[i]) * inv_dt;
        vp_y_[i] = (s.wp_y[i] - s.wp_prev_y[i]) * inv_dt;
      }
    });
  }

  // 3. Group velocity (4.23) from the velocities of the last step.
  kernels::group_adapt(p_.navigation.mu_v, {s.vg_x, s.vg_y, s.v_x, s.v_y, psi_x_, psi_y_});
  kernels::combine(weights_, {neighbors_, count_, n_max, active_, psi_x_, psi_y_, s.vg_x, s.vg_y});

  // 4. Fish-prey velocity (4.8)-(4.24), evasion decisions (4.25)-(4.31), new references (5.1).
  const bool pred = s.predator.active;
  const kernels::NavigationView nv{s.x, s.y, s.theta, s.wf_x, s.wf_y, s.wp_x, s.wp_y,
                                   pred ? std::span<const double>(vp_x_) : std::span<const double>(psi_x_),
                                   pred ? std::span<const double>(vp_y_) : std::span<const double>(psi_y_),
                                   s.vg_x, s.vg_y, neighbors_, count_, n_max, g, s.v_x, s.v_y, s.delta_x,
                                   s.delta_y, s.mode, s.xd, s.yd, s.thetad, s.vd, s.wd, s.evade_x0, s.evade_y0};
  kernels::navigation(nav_, nv);

  // 5. The predator: captures, then its reference (4.34).
  if (pred) predator_step(s, g, captures);
}

void Navigator::predator_step(FleetState& s, const kernels::GridView& g, std::int64_t& captures) {
  PredatorState& q = s.predator;
  // [choice] it sees the true positions and chases the nearest active agent (ties by id).
  const std::int32_t target = kernels::nearest(g, q.x, q.y);
  q.target = target;
  // Captures: every agent within the capture radius counts once; removed only if the scene asks.
  kernels::for_each_within(g, q.x, q.y, p_.predator.capture_radius, [&](std::int32_t id, double, double, double) {
    const auto i = static_cast<std::size_t>(id);
    if (!s.caught[i]) {
      s.caught[i] = 1;
      ++captures;
    }
    if (p_.predator.remove_captured) s.mode[i] = static_cast<std::uint8_t>(kernels::Mode::kCaptured);
  });
  // (4.34): the reference leaves the predator's position at c v_max toward its target; it is
  // restarted at the predator's pose each step and runs straight (w_d = 0) [choice].
  q.xd = q.x;
  q.yd = q.y;
  q.vd = p_.predator.speed_factor * p_.navigation.v_max;
  q.wd = 0.0;
  if (target >= 0) {
    const auto t = static_cast<std::size_t>(target);
    q.thetad = std::atan2(s.y[t] - q.y, s.x[t] - q.x);
  } else {
    q.thetad = q.theta;
    q.vd = 0.0;
  }
}

}  // namespace shoal::sim
