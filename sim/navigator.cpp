#include "sim/navigator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "kernels/agent_math.hpp"
#include "kernels/capture_agent.hpp"
#include "kernels/neighbors.hpp"
#include "kernels/parallel.hpp"

namespace shoal::sim {
namespace {

// Scene choices read in one place each (the lead turns these strings into enums).
bool evasion_replans(const SceneParams& p) { return p.evasion.heading == EvasionHeading::kReplan; }
bool evasion_side_from_truth(const SceneParams& p) { return p.evasion.side_from == EvasionSide::kTruth; }
bool predator_chases_estimate(const SceneParams& p) { return p.predator.target_estimate == PredatorAim::kAtc; }

}  // namespace

kernels::NavigationParams navigation_params(const SceneParams& p) {
  kernels::NavigationParams nav;
  nav.dt = p.scene.dt;
  nav.r_p = p.navigation.r_p;
  nav.spacing = p.navigation.spacing;
  nav.reunion_range = p.navigation.reunion_range;
  nav.range = p.navigation.range;
  nav.alpha = p.navigation.alpha;
  nav.beta = p.navigation.beta;
  nav.lambda = p.navigation.lambda;
  nav.gamma = p.navigation.gamma;
  nav.v_max = p.navigation.v_max;
  nav.food_softening = p.navigation.food_softening;
  nav.v_e = p.evasion.speed;
  nav.theta_c = p.evasion.theta_c_deg * std::numbers::pi / 180.0;
  nav.predator = p.predator.enabled;
  nav.replan = evasion_replans(p);
  nav.side_from_truth = evasion_side_from_truth(p);
  nav.exit_margin = p.evasion.exit_margin;
  return nav;
}

kernels::SensingParams food_sensing(const SceneParams& p, std::int64_t step) {
  return {static_cast<std::uint64_t>(p.scene.seed),
          static_cast<std::uint64_t>(step),
          kernels::Stream::kFoodDirection,
          kernels::Stream::kFoodDistance,
          p.sensing.noise_u,
          p.sensing.noise_d,
          p.navigation.mu,
          p.food.x,
          p.food.y};
}

kernels::SensingParams predator_sensing(const SceneParams& p, std::int64_t step, double qx, double qy) {
  return {static_cast<std::uint64_t>(p.scene.seed),
          static_cast<std::uint64_t>(step),
          kernels::Stream::kPredatorDirection,
          kernels::Stream::kPredatorDistance,
          p.sensing.noise_u,
          p.sensing.noise_d,
          p.navigation.mu,
          qx,
          qy};
}

Navigator::Navigator(const SceneParams& p, std::size_t n) : p_(p), grid_(0) {
  weights_ = p.navigation.weights;
  nav_ = navigation_params(p);
  resize(n);
}

void Navigator::resize(std::size_t n) {
  const SceneParams& p = p_;
  held_.reset();
  grid_.resize(n);
  neighbors_.assign(n * static_cast<std::size_t>(p.navigation.n_max), -1);
  count_.assign(n, 0);
  active_.assign(n, 1);
  psi_.assign(2 * n, 0.0);
  const std::size_t m = p.predator.enabled ? n : 0;
  vp_x_.assign(m, 0.0);
  vp_y_.assign(m, 0.0);
}

std::size_t Navigator::bytes() const {
  return grid_.bytes() + neighbors_.capacity() * 4 + count_.capacity() + active_.capacity() +
         (psi_.capacity() + vp_x_.capacity() + vp_y_.capacity()) * sizeof(double);
}

kernels::GridView Navigator::current_grid(const FleetState& s) {
  if (!held_) held_ = grid_.build(p_.navigation.range, s.x, s.y, active_);
  return *held_;
}

void Navigator::restore(std::span<const std::int32_t> neighbors, std::span<const std::uint8_t> counts) {
  held_.reset();
  std::copy(neighbors.begin(), neighbors.end(), neighbors_.begin());
  std::copy(counts.begin(), counts.end(), count_.begin());
}

void Navigator::diffuse(FleetState& s, const kernels::SensingParams& sp, Column<double>& wx, Column<double>& wy,
                        bool predator) {
  kernels::adapt(sp, {s.x, s.y, wx, wy, active_, psi_, ids_});
  kernels::CombineView cv{neighbors_, count_, static_cast<std::size_t>(p_.navigation.n_max), active_, psi_, wx, wy};
  if (predator) {
    cv.prev_x = s.wp_prev_x, cv.prev_y = s.wp_prev_y;
    cv.rate_x = vp_x_, cv.rate_y = vp_y_;
    cv.inv_dt = 1.0 / p_.scene.dt;
  }
  kernels::combine(weights_, cv);
}

void Navigator::navigate(FleetState& s, std::int64_t step, std::int64_t& captures,
                         std::span<const std::uint8_t> counted, FleetParts* parts) {
  const kernels::GridView g = navigate_fleet(s, step);
  // 5. The predator: its target, captures, then its reference (4.34).
  if (s.predator.active) captures += predator_step(p_, s, g, step, ids_, counted, parts);
}

kernels::GridView Navigator::navigate_fleet(FleetState& s, std::int64_t step) {
  const std::size_t n = s.n;
  const auto n_max = static_cast<std::size_t>(p_.navigation.n_max);
  const auto captured = static_cast<std::uint8_t>(kernels::Mode::kCaptured);
  // One thread, in vector lanes (the byte columns do not overlap; a bool reduction would not
  // vectorise).
  const std::uint8_t* __restrict mode = s.mode.data();
  std::uint8_t* __restrict active = active_.data();
  std::uint8_t changed = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t a = mode[i] != captured;
    changed |= a ^ active[i];
    active[i] = a;
  }
  const bool mask_changed = changed != 0;

  // 1. Cell list and neighbourhoods N_k (docs/model.md s3), ordered by (distance, id): the one the
  // metrics built on these positions if the mask is the same, else a new one.
  const kernels::GridView g = held_ && !mask_changed ? *held_ : grid_.build(p_.navigation.range, s.x, s.y, active_);
  held_.reset();
  kernels::neighbors({p_.navigation.range, n_max}, g, {neighbors_, count_, s.flags});

  // 2. Sensing and ATC diffusion (4.4)-(4.7) of the food estimate, then of the predator's, whose
  // combine also keeps the estimate it replaces and the predator velocity (4.33) from the change.
  diffuse(s, food_sensing(p_, step), s.wf_x, s.wf_y, false);
  if (s.predator.active) diffuse(s, predator_sensing(p_, step, s.predator.x, s.predator.y), s.wp_x, s.wp_y, true);

  // 3. Group velocity (4.23) from the velocities of the last step.
  kernels::group_adapt(p_.navigation.mu_v, {s.vg_x, s.vg_y, s.v_x, s.v_y, psi_});
  kernels::combine(weights_, {neighbors_, count_, n_max, active_, psi_, s.vg_x, s.vg_y});

  // 4. Fish-prey velocity (4.8)-(4.24), evasion decisions (4.25)-(4.31), new references (5.1).
  // The predator velocity is read only with an active predator; without one, any n values serve.
  const bool pred = s.predator.active;
  const kernels::NavigationView nv{
      .x = s.x,
      .y = s.y,
      .theta = s.theta,
      .wf_x = s.wf_x,
      .wf_y = s.wf_y,
      .wp_x = s.wp_x,
      .wp_y = s.wp_y,
      .vp_x = pred ? std::span<const double>(vp_x_) : std::span<const double>(psi_).first(n),
      .vp_y = pred ? std::span<const double>(vp_y_) : std::span<const double>(psi_).last(n),
      .vg_x = s.vg_x,
      .vg_y = s.vg_y,
      .neighbors = neighbors_,
      .count = count_,
      .n_max = n_max,
      .grid = g,
      .v_x = s.v_x,
      .v_y = s.v_y,
      .delta_x = s.delta_x,
      .delta_y = s.delta_y,
      .mode = s.mode,
      .xd = s.xd,
      .yd = s.yd,
      .thetad = s.thetad,
      .vd = s.vd,
      .wd = s.wd,
      .evade_x0 = s.evade_x0,
      .evade_y0 = s.evade_y0,
  };
  // Assumption 4: every agent knows the enemy's orientation (used by the side rule when chosen).
  nav_.predator_theta = pred ? s.predator.theta : 0.0;
  kernels::navigation(nav_, nv);
  return g;
}

std::int64_t capture_agents(const SceneParams& p, const kernels::GridView& g, double qx, double qy,
                            std::span<std::uint8_t> caught, std::span<std::uint8_t> mode,
                            std::span<const std::uint8_t> counted) {
  const double radius = p.predator.capture_radius, r2 = radius * radius;
  const int remove = p.predator.remove_captured ? 1 : 0;
  std::int64_t fresh = 0;
  // The cell list holds the active agents; its window visits those with d2 <= r2.
  kernels::for_each_within(g, qx, qy, radius, [&](std::int32_t id, double, double, double d2) {
    const auto i = static_cast<std::size_t>(id);
    if (!counted.empty() && counted[i] == 0) return;  // another part's agent: that part counts it
    int c = caught[i], m = mode[i];
    fresh += kernels::capture_agent(d2, r2, remove, c, m);
    caught[i] = static_cast<std::uint8_t>(c);
    mode[i] = static_cast<std::uint8_t>(m);
  });
  return fresh;
}

std::int64_t predator_step(const SceneParams& p, FleetState& s, const kernels::GridView& g, std::int64_t step,
                           std::span<const std::uint64_t> ids, std::span<const std::uint8_t> counted,
                           FleetParts* parts) {
  PredatorState& q = s.predator;
  // [choice] it finds the nearest active agent (ties by id) by the true positions: "it searches for
  // the closest UAV and tracks only that node at a time". This part's nearest first (ties by index,
  // which is increasing id), then the fleet's by (d2, id).
  PredatorTarget target;
  if (const std::int32_t t = kernels::nearest(g, q.x, q.y); t >= 0) {
    const auto ti = static_cast<std::size_t>(t);
    const double dx = s.x[ti] - q.x, dy = s.y[ti] - q.y;
    target = {dx * dx + dy * dy, ids.empty() ? t : static_cast<std::int64_t>(ids[ti]), s.x[ti], s.y[ti]};
  }
  std::int64_t captures = capture_agents(p, g, q.x, q.y, s.caught, s.mode, counted);
  if (parts != nullptr) {
    target = parts->nearest(target);
    captures = parts->captures(captures);
  }
  predator_reference(p, step, target.id, target.id < 0 ? 0.0 : target.x, target.id < 0 ? 0.0 : target.y, q);
  return captures;
}

void predator_reference(const SceneParams& p, std::int64_t step, std::int64_t target, double tx, double ty,
                        PredatorState& q) {
  const bool retarget = target != q.target;
  q.target = target;
  // (4.34): the reference leaves the predator's position at c v_max toward its target; it is
  // restarted at the predator's pose each step and runs straight (w_d = 0) [choice].
  q.xd = q.x;
  q.yd = q.y;
  q.vd = p.predator.speed_factor * p.navigation.v_max;
  q.wd = 0.0;
  if (target < 0) {
    q.thetad = q.theta;
    q.vd = 0.0;
    return;
  }
  if (!predator_chases_estimate(p)) {
    q.wn_x = tx;
    q.wn_y = ty;
  } else {
    update_target_estimate(p, step, tx, ty, retarget, q);
  }
  q.thetad = kernels::atan2_poly(q.wn_y - q.y, q.wn_x - q.x);
}

void update_target_estimate(const SceneParams& p, std::int64_t step, double tx, double ty, bool restart,
                            PredatorState& q) {
  // [choice] w^n of (4.34): the predator is an ATC node (4.4) of its own, estimating its target's
  // position from its measurements (4.5)-(4.7) with the scene's sensing noise on streams of its own.
  // Alone in its network, the combine step is the identity (a = 1), so w^n is the adapt step:
  // w^n <- w^n + mu u (d^ - u w^n). It corrects the estimate along the line of sight only; the
  // component across it keeps its old value until the line of sight turns. On a new target the
  // estimate restarts at the predator's own position, so the first step gives the fix x_p + d u.
  if (restart) {
    q.wn_x = q.x;
    q.wn_y = q.y;
  }
  kernels::SensingParams sp{static_cast<std::uint64_t>(p.scene.seed),
                            static_cast<std::uint64_t>(step),
                            kernels::Stream::kTargetDirection,
                            kernels::Stream::kTargetDistance,
                            p.sensing.noise_u,
                            p.sensing.noise_d,
                            p.navigation.mu,
                            tx,
                            ty};
  const double px[1] = {q.x}, py[1] = {q.y}, wx[1] = {q.wn_x}, wy[1] = {q.wn_y};
  const std::uint8_t on[1] = {1};
  double psi[2] = {0, 0};
  kernels::adapt_range(sp, {px, py, wx, wy, on, psi}, 0, 1);
  q.wn_x = psi[0];
  q.wn_y = psi[1];
}

}  // namespace shoal::sim
