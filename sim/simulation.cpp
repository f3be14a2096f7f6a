#include "sim/simulation.hpp"

#include <string>

#include "kernels/control.hpp"
#include "kernels/types.hpp"

namespace shoal::sim {
namespace {

std::string column_of(std::uint8_t flags) {
  if (flags & kernels::kFlagFlSingular) return "u1 (feedback linearisation singular: |u1| below control.fl_min_speed)";
  if (flags & kernels::kFlagNonFinite) return "a non-finite value";
  if (flags & kernels::kFlagBeyondPoly)
    return "an angle past the GPU's polynomials (|x| >= 1e5 rad); use --backend cpu";
  return "flag " + std::to_string(flags);
}

}  // namespace

Simulation::Simulation(Scene scene)
    : scene_(std::move(scene)), clock_(StepClock::of(scene_)), backend_(make_backend(scene_)) {}

Simulation::~Simulation() = default;

void Simulation::advance(std::int64_t k) {
  const bool first = clock_.at_step_start(substep_);
  if (first && scene_.params.navigation.enabled) {
    // 1. Navigation (ch. 4), once per Delta t: neighbours, sensing and diffusion, fish-prey
    //    velocity, evasion decisions, new references (5.1)/(4.25), predator reference (4.34).
    captures_ += backend_->navigate(step_index());
    check_flags("navigation");
  }
  // 2. Control substeps (ch. 5): controller, plant, reference, at h = Delta t / substeps.
  const int flagged = backend_->advance(static_cast<int>(k), first);
  if (flagged >= 0) {
    // The failing agent stopped at its flagged substep; report that time (other agents went on).
    substep_ += flagged + 1;
    check_flags("control");
  }
  substep_ += k;
}

void Simulation::step() { advance(clock_.substeps - substep_ % clock_.substeps); }

void Simulation::check_flags(const char* phase) {
  // Kernels never throw; they raise per-agent flags that become one clear error here.
  if (const auto bad = backend_->first_flag()) {
    throw SimulationError(std::string(phase) + " failed at t = " + std::to_string(time()) + " s (navigation step " +
                          std::to_string(step_index()) + "), agent " + std::to_string(bad->agent) + ": " +
                          column_of(bad->flags));
  }
}

void Simulation::restore(const FleetState& state, std::span<const std::int32_t> neighbor_ids,
                         std::span<const std::uint8_t> neighbor_counts, std::int64_t substep, std::int64_t captures) {
  backend_->restore(state, neighbor_ids, neighbor_counts);
  substep_ = substep;
  captures_ = captures;
}

StepMetrics compute_metrics(Simulation& sim) { return sim.metrics(); }

FrameView Simulation::frame() const { return frame_of(state(), nullptr, true); }

FrameView Simulation::device_frame() const {
  const DeviceAgents* device = backend_->device_agents();
  if (device == nullptr) return frame();
  // No readback: the summary (and the counts) come from the device, the columns are stale.
  FrameView f = frame_of(backend_->host_state(), device, false);
  f.summary = device->summarize(f.has_predator, f.predator_x, f.predator_y, interest_near2(f.r_p));
  f.counts = {static_cast<std::int64_t>(f.summary->forage), static_cast<std::int64_t>(f.summary->evade),
              static_cast<std::int64_t>(f.summary->captured)};
  f.host = [this](const FrameNeeds& needs) { return frame_of(backend_->frame_state(needs), nullptr, needs.neighbors); };
  return f;
}

FrameView Simulation::frame_of(const FleetState& s, const DeviceAgents* device, bool with_neighbors) const {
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
  if (p.navigation.enabled) {  // the estimate columns are sized only with navigation
    f.wf_x = s.wf_x;
    f.wf_y = s.wf_y;
    f.wp_x = s.wp_x;
    f.wp_y = s.wp_y;
  }
  if (with_neighbors) f.neighbors = neighbors();
  f.max_neighbors = p.navigation.enabled ? static_cast<std::int32_t>(p.navigation.n_max) : 0;
  f.has_predator = s.predator.active;
  f.predator_x = s.predator.x;
  f.predator_y = s.predator.y;
  f.predator_theta = s.predator.theta;
  f.has_food = p.navigation.enabled;
  f.food_x = p.food.x;
  f.food_y = p.food.y;
  f.r_p = p.navigation.r_p;
  for (std::size_t i = 0; device == nullptr && i < s.n; ++i) {  // a device frame: from its summary
    switch (static_cast<kernels::Mode>(s.mode[i])) {
      case kernels::Mode::kForage:
        ++f.counts.forage;
        break;
      case kernels::Mode::kEvade:
        ++f.counts.evade;
        break;
      case kernels::Mode::kCaptured:
        ++f.counts.captured;
        break;
    }
  }
  f.captures = captures_;
  f.device = device;
  return f;
}

}  // namespace shoal::sim
