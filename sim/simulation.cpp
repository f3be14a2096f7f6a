#include "sim/simulation.hpp"

#include <cmath>
#include <numbers>
#include <string>

#include "kernels/control.hpp"
#include "kernels/integrate.hpp"
#include "kernels/random.hpp"
#include "sim/navigator.hpp"

namespace shoal::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// The fused trig-free substep kernel covers the default loop: backstepping, zero-order hold.
bool fused_substeps(const kernels::ControlParams& c, const SceneParams& p) {
  return c.law == kernels::ControlLaw::kBackstepping && p.scene.integrator != "rk4";
}

// One control substep of the predator (4.34) on the plain kernels.
void predator_substep(PredatorState& q, const kernels::ControlParams& control, double h) {
  if (!q.active) return;
  std::uint8_t mode = static_cast<std::uint8_t>(kernels::Mode::kEvade), flag = 0;
  // [choice] the predator tracks its reference with the evasion gains (k1, k2, k3) of (5.12).
  kernels::ControlParams pc = control;
  pc.law = kernels::ControlLaw::kBackstepping;
  pc.limits.enabled = false;
  const kernels::ControlView qv{{&q.x, 1}, {&q.y, 1}, {&q.theta, 1}, {&q.xd, 1}, {&q.yd, 1}, {&q.thetad, 1},
                                {&q.vd, 1}, {&q.wd, 1}, {&mode, 1}, {}, {}, {&q.u1, 1}, {&q.u2, 1},
                                {&q.x3, 1}, {&flag, 1}};
  kernels::control_range(pc, qv, 0, 1);
  kernels::arc_range({{&q.x, 1}, {&q.y, 1}, {&q.theta, 1}, {&q.u1, 1}, {&q.u2, 1}}, h, 0, 1);
  kernels::arc_range({{&q.xd, 1}, {&q.yd, 1}, {&q.thetad, 1}, {&q.vd, 1}, {&q.wd, 1}}, h, 0, 1);
}

std::string column_of(std::uint8_t flags) {
  if (flags & kernels::kFlagFlSingular) return "u1 (feedback linearisation singular: |u1| below control.fl_min_speed)";
  if (flags & kernels::kFlagNonFinite) return "a non-finite value";
  return "flag " + std::to_string(flags);
}

}  // namespace

kernels::ControlParams control_params(const SceneParams& p) {
  kernels::ControlParams c;
  c.law = p.control.law == "feedback_linearization" ? kernels::ControlLaw::kFeedbackLinearization
                                                     : kernels::ControlLaw::kBackstepping;
  c.evade = {p.control.k1, p.control.k2, p.control.k3};
  c.forage = {p.control.k4, p.control.k5, p.control.k6};
  c.a1 = p.control.a1;
  c.a2 = p.control.a2;
  c.a3 = p.control.a3;
  c.a4 = p.control.a4;
  c.fl_variant = p.control.fl_variant == "literal" ? kernels::FlVariant::kLiteral
                                                   : kernels::FlVariant::kWithReferenceVelocity;
  c.fl_min_speed = p.control.fl_min_speed;
  c.gamma2 = p.evasion.gamma2;
  c.limits = {p.control.limits, p.control.u1_max, p.control.u2_max, p.control.du1_max, p.control.du2_max};
  c.h = p.scene.dt / static_cast<double>(p.scene.substeps);
  return c;
}

void initialize_fleet(const SceneParams& p, FleetState& s) {
  const bool nav = p.navigation.enabled;
  if (p.fleet.layout == "list") {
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
    // [choice, MODEL.md s8] a square lattice of spacing fleet.spacing from the origin corner, with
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
  }
}

Simulation::Simulation(Scene scene) : scene_(std::move(scene)) {
  const SceneParams& p = scene_.params;
  control_ = control_params(p);
  h_ = control_.h;
  initialize_fleet(p, state_);
  if (p.navigation.enabled) navigator_ = std::make_unique<Navigator>(p, state_.n);
}

Simulation::~Simulation() = default;

std::span<const std::int32_t> Simulation::neighbors() const {
  return navigator_ ? navigator_->neighbors() : std::span<const std::int32_t>{};
}

void Simulation::step(const SubstepHook& on_substep) {
  // 1. Navigation (ch. 4), once per Delta t: neighbours, sensing and diffusion, fish-prey velocity,
  //    evasion decisions, new references (5.1)/(4.25), predator reference (4.34).
  if (navigator_) {
    navigator_->navigate(state_, step_index(), captures_);
    check_flags("navigation");
  }
  // 2. Control substeps (ch. 5): controller, plant, reference, at h = Delta t / substeps.
  const std::int64_t substeps = scene_.params.scene.substeps;
  if (!on_substep && fused_substeps(control_, scene_.params)) {
    // Nobody looks between substeps: each agent runs all of them while its columns sit in
    // registers (the same arithmetic as substep() one at a time, so the same bits). Agents do not
    // interact within a step, nor with the predator, which then runs its own substeps.
    const int first = kernels::zoh_substeps(control_, state_.zoh_view(), static_cast<int>(substeps), true);
    if (first >= 0) {
      // The failing agent stopped at its flagged substep; report that time (other agents went on).
      substep_ += first + 1;
      check_flags("control");
    }
    for (std::int64_t k = 0; k < substeps; ++k) predator_substep(state_.predator, control_, h_);
    substep_ += substeps;
    return;
  }
  for (std::int64_t k = 0; k < substeps; ++k) {
    substep();
    if (on_substep) on_substep(*this);
  }
}

void Simulation::substep() {
  FleetState& s = state_;
  if (fused_substeps(control_, scene_.params)) {
    // One fused pass, trig-free: the unit headings are resynced from the angles at the first
    // substep of each navigation step and carried (rotated) through the others.
    const bool resync = substep_ % scene_.params.scene.substeps == 0;
    kernels::zoh_substeps(control_, s.zoh_view(), 1, resync);
  } else {
    kernels::ControlView cv = s.control_view();
    if (scene_.params.scene.integrator == "rk4") {
      kernels::closed_loop_rk4(control_, cv, {s.x, s.y, s.theta});
    } else {
      kernels::control(control_, cv);
      kernels::arc(s.plant_view(), h_);
    }
    kernels::arc(s.reference_view(), h_);
  }
  predator_substep(s.predator, control_, h_);
  ++substep_;
  check_flags("control");
}

void Simulation::check_flags(const char* phase) {
  // Kernels never throw; they raise per-agent flags that become one clear error here. The lowest
  // agent id is reported, so the message does not depend on thread count.
  const FleetState& s = state_;
  for (std::size_t i = 0; i < s.n; ++i) {
    if (s.flags[i] != 0) {
      throw SimulationError(std::string(phase) + " failed at t = " + std::to_string(time()) + " s (navigation step " +
                            std::to_string(step_index()) + "), agent " + std::to_string(i) + ": " + column_of(s.flags[i]));
    }
  }
}

kernels::GridView Simulation::current_grid() {
  if (!navigator_) return {};
  return navigator_->grid_buffers().build(scene_.params.navigation.range, state_.x, state_.y, navigator_->active());
}

std::size_t Simulation::bytes() const { return state_.bytes() + (navigator_ ? navigator_->bytes() : 0); }

FrameView Simulation::frame() const {
  const FleetState& s = state_;
  const SceneParams& p = scene_.params;
  FrameView f;
  f.t = time();
  f.step = step_index();
  f.x = s.x;
  f.y = s.y;
  f.theta = s.theta;
  f.mode = s.mode;
  f.u1 = s.u1;
  f.xd = s.xd;
  f.yd = s.yd;
  f.neighbors = neighbors();
  f.max_neighbors = navigator_ ? static_cast<std::int32_t>(p.navigation.n_max) : 0;
  f.has_predator = s.predator.active;
  f.predator_x = s.predator.x;
  f.predator_y = s.predator.y;
  f.predator_theta = s.predator.theta;
  f.has_food = p.navigation.enabled;
  f.food_x = p.food.x;
  f.food_y = p.food.y;
  f.r_p = p.navigation.r_p;
  for (std::size_t i = 0; i < s.n; ++i) {
    switch (static_cast<kernels::Mode>(s.mode[i])) {
      case kernels::Mode::kForage: ++f.counts.forage; break;
      case kernels::Mode::kEvade: ++f.counts.evade; break;
      case kernels::Mode::kCaptured: ++f.counts.captured; break;
    }
  }
  f.captures = captures_;
  return f;
}

}  // namespace shoal::sim
