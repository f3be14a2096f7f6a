#include "gpu/gpu_backend.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <future>
#include <initializer_list>
#include <optional>
#include <type_traits>

#include "gpu/diffusion.hpp"
#include "gpu/gl.hpp"
#include "gpu/gl_context.hpp"
#include "gpu/gpu_error.hpp"
#include "gpu/grid.hpp"
#include "gpu/navigation.hpp"
#include "gpu/shader.hpp"
#include "gpu/zoh_substeps.hpp"
#include "kernels/fleet_summary.hpp"
#include "kernels/neighbors.hpp"
#include "kernels/parallel.hpp"
#include "sim/grid_buffers.hpp"
#include "sim/metrics.hpp"
#include "sim/navigator.hpp"
#include "sim/output_schema.hpp"
#include "sim/substeps.hpp"

namespace shoal::gpu {

std::optional<std::string> gpu_backend_refusal(const sim::SceneParams& p) {
  const std::string head = "scene.backend = \"gpu\" runs scenes with ";
  if (p.control.law != kernels::ControlLaw::kBackstepping) return head + "control.law = \"backstepping\" only";
  if (p.scene.integrator != sim::Integrator::kZoh) return head + "scene.integrator = \"zoh\" only";
  return std::nullopt;
}

std::vector<std::pair<std::string, std::string>> describe_context(const GlContext& ctx) {
  return {{"gl_renderer", ctx.renderer()},
          {"gl_version", ctx.version()},
          {"gl_version_number", std::to_string(ctx.version_number())},
          {"gl_profile", ctx.core_profile() ? "core" : "compatibility"},
          {"gl_vendor", ctx.vendor()},
          {"egl_vendor", ctx.egl_vendor()},
          {"egl_device", ctx.device()}};
}

namespace {

// Every device buffer of the backend for n agents: the substep kernel's columns, and with
// navigation the cell list, the neighbour rows, the three diffusions (food w^f, predator w^p, group
// v^g with the velocities v; they read the cell list's positions and active bytes and the
// neighbour rows in place) and the navigation columns.
struct DeviceColumns {
  ZohBuffers zoh;
  GridBuffers grid;
  NeighborBuffers rows;
  DiffusionBuffers food, pred, group;
  NavigationBuffers nav;
  ColumnBuffer parent, entry_pairs, parts;  // the metrics': union-find by entry, (min d2, close) by entry, partials
  void reshape(std::size_t n, std::size_t n_max, bool navigation) {
    zoh.reshape(n);
    if (!navigation) return;
    grid.reshape(n);
    rows.reshape(n, n_max);
    for (DiffusionBuffers* b : {&food, &pred, &group}) b->reshape(n, 0, false);  // inputs: grid and rows
    nav.reshape(n);
    parent.reshape(1, column_stride(n), 4);
    entry_pairs.reshape(2, column_stride(n), 8);
  }
  std::size_t bytes() const {
    return zoh.bytes() + grid.bytes() + rows.bytes() + food.bytes() + pred.bytes() + group.bytes() + nav.bytes() +
           parent.bytes() + entry_pairs.bytes() + parts.bytes();
  }
};

// The navigation step's programs and the host copies the metrics and checkpoints read: rows and
// counts, the active mask of the last step (the metrics' cell list, as the CPU navigator's), and a
// cell list for the metrics.
struct DeviceNavigation {
  DeviceNavigation(GlContext& ctx, const sim::SceneParams& p, std::size_t n)
      : grid_kernels(ctx),
        diffusion(ctx),
        kernels(ctx),
        metrics{metrics_program(0), metrics_program(1), metrics_program(2), metrics_program(3)},
        params(sim::navigation_params(p)),
        n_max(static_cast<std::size_t>(p.navigation.n_max)),
        host_grid(n),
        host_rows(n * n_max, -1),
        host_counts(n, 0),
        host_active(n, 1) {}
  // metrics.comp packs the partials at the offsets the output schema defines (PART_<FIELD>).
  static ComputeProgram metrics_program(int pass) {
    std::vector<std::string> defines = sim::metrics_partial_defines();
    defines.insert(defines.begin(), {"LOCAL_SIZE 64", "PASS " + std::to_string(pass)});
    return ComputeProgram("metrics.comp", defines);
  }
  GridKernels grid_kernels;
  DiffusionKernels diffusion;
  NavigationKernels kernels;
  std::array<ComputeProgram, 4> metrics;  // metrics.comp's passes 0..3
  kernels::NavigationParams params;
  std::size_t n_max;
  sim::GridBuffers host_grid;
  std::vector<std::int32_t> host_rows;
  std::vector<std::uint8_t> host_counts, host_active;
  bool rows_stale = false, active_stale = false;
};

class GpuBackend final : public sim::Backend, public sim::DeviceAgents {
 public:
  GpuBackend(const sim::SceneParams& p, sim::FleetState initial)
      : p_(p),
        ctx_(shared_context(ContextNeeds::kCompute)),
        state_(std::move(initial)),
        control_(sim::control_params(p)),
        zoh_(*ctx_),
        frame_("frame_instances.comp", {"LOCAL_SIZE " + std::to_string(kFrameLocalSize)}),
        guard_("first_non_finite.comp", {"LOCAL_SIZE " + std::to_string(kFrameLocalSize),
                                         std::string("NAVIGATION ") + (p.navigation.enabled ? "1" : "0")}),
        first_flag_("first_flag.comp", {"LOCAL_SIZE " + std::to_string(kFrameLocalSize)}),
        summary_("fleet_summary.comp", {"LOCAL_SIZE " + std::to_string(kFrameLocalSize)}),
        density_("density_splat.comp", {"LOCAL_SIZE " + std::to_string(kFrameLocalSize)}),
        first_(1, 1, 4) {
    if (p.navigation.enabled) {
      if (static_cast<std::size_t>(p.navigation.n_max) > kernels::kMaxNearest)
        throw sim::SceneError("scene.backend = \"gpu\" runs navigation.n_max <= 255 only");
      nav_ = std::make_unique<DeviceNavigation>(*ctx_, p, state_.n);
    }
    c_.reshape(state_.n, static_cast<std::size_t>(p.navigation.n_max), p.navigation.enabled);
    upload();
  }
  ~GpuBackend() override { ctx_->make_current(); }

  std::string_view name() const override { return "gpu"; }
  std::vector<std::pair<std::string, std::string>> describe() const override {
    auto d = describe_context(*ctx_);
    d.emplace_back("frames_drawn_from_device", std::to_string(device_frames_));
    d.emplace_back("rows_read_back_asynchronously", std::to_string(async_snapshots_));
    d.emplace_back("metrics_on_device", std::to_string(device_metrics_));
    d.emplace_back("density_fields_on_device", std::to_string(device_density_));
    return d;
  }
  const sim::DeviceAgents* device_agents() override { return this; }
  const sim::FleetState& host_state() override { return state_; }  // the predator is the host's own
  std::vector<std::uint64_t> splat_density(double cx, double cy, double ppm, double half_w, double half_h,
                                           double inv_cell, int cols, int rows) const override {
    ctx_->make_current();
    const std::size_t cells = static_cast<std::size_t>(cols) * static_cast<std::size_t>(rows);
    density_sums_.reshape(2, column_stride(std::max<std::size_t>(cells, 1)), 4);
    density_sums_.fill32(0, 0u), density_sums_.fill32(1, 0u);
    density_.set("n", static_cast<std::uint32_t>(c_.zoh.n));
    density_.set("stride", static_cast<std::uint32_t>(c_.zoh.plant.stride()));
    density_.set("cx", cx), density_.set("cy", cy), density_.set("ppm", ppm);
    density_.set("half_w", half_w), density_.set("half_h", half_h), density_.set("inv_cell", inv_cell);
    density_.set("cols", static_cast<std::int32_t>(cols)), density_.set("rows", static_cast<std::int32_t>(rows));
    density_.set("cells_stride", static_cast<std::uint32_t>(density_sums_.stride()));
    c_.zoh.plant.bind(0), c_.zoh.modes.bind(1), density_sums_.bind(2);
    density_.dispatch(c_.zoh.n, kFrameLocalSize);
    std::vector<std::uint32_t> lo(cells), hi(cells);
    density_sums_.download(0, std::span<std::uint32_t>(lo));
    density_sums_.download(1, std::span<std::uint32_t>(hi));
    std::vector<std::uint64_t> sums(cells);
    for (std::size_t k = 0; k < cells; ++k) sums[k] = static_cast<std::uint64_t>(hi[k]) << 32 | lo[k];
    ++device_density_;
    return sums;
  }
  kernels::SummaryPart summarize(bool predator, double px, double py, double near2) const override {
    ctx_->make_current();
    const std::size_t n = c_.zoh.n, blocks = (n + kernels::kSummaryBlock - 1) / kernels::kSummaryBlock;
    constexpr std::size_t kFields = sizeof(kernels::SummaryPart) / sizeof(double);
    static_assert(kFields == 21, "fleet_summary.comp stores 21 doubles a part");
    summary_parts_.reshape(1, (blocks + 1) * kFields, 8);
    summary_.set("n", static_cast<std::uint32_t>(n));
    summary_.set("stride", static_cast<std::uint32_t>(c_.zoh.plant.stride()));
    summary_.set("blocks", static_cast<std::uint32_t>(blocks));
    summary_.set("predator", predator ? 1 : 0);
    summary_.set("px", px), summary_.set("py", py), summary_.set("near2", near2);
    c_.zoh.plant.bind(0), c_.zoh.modes.bind(1), summary_parts_.bind(2);
    summary_.set("pass_index", 0);
    summary_.dispatch(blocks, kFrameLocalSize);
    summary_.set("pass_index", 1);
    summary_.dispatch(1, kFrameLocalSize);
    std::array<double, kFields> total;
    summary_parts_.download(0, blocks * kFields, std::span<double>(total));
    kernels::SummaryPart s;
    std::memcpy(&s, total.data(), sizeof s);  // 21 doubles, the shader's store order
    return s;
  }
  void write_instances(unsigned buffer, double cx, double cy, const std::uint32_t colors[4]) const override {
    ctx_->make_current();
    frame_.set("n", static_cast<std::uint32_t>(c_.zoh.n));
    frame_.set("stride", static_cast<std::uint32_t>(c_.zoh.plant.stride()));
    frame_.set("cx", cx);
    frame_.set("cy", cy);
    frame_.set("color0", colors[0]), frame_.set("color1", colors[1]);
    frame_.set("color2", colors[2]), frame_.set("color_other", colors[3]);
    c_.zoh.plant.bind(0), c_.zoh.modes.bind(1);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, buffer);
    frame_.dispatch(c_.zoh.n, kFrameLocalSize);
    glMemoryBarrier(GL_VERTEX_ATTRIB_ARRAY_BARRIER_BIT);  // the draw reads what the dispatch wrote
    ++device_frames_;
  }

  // sim::Navigator::navigate on the device, stage for stage; only the predator's own reference
  // (one UAV) is computed on the host, from the target the device found.
  std::int64_t navigate(std::int64_t step) override {
    ctx_->make_current();
    poll_rows(false);
    DeviceNavigation& d = *nav_;
    const std::size_t n = state_.n;
    const double range = p_.navigation.range;
    sim::PredatorState& q = state_.predator;
    // 1. Active mask, cell list and neighbourhoods.
    d.kernels.active(c_.zoh.modes, n, c_.grid.active);
    c_.zoh.plant.copy_column(0, c_.grid.position, 0), c_.zoh.plant.copy_column(1, c_.grid.position, 1);
    d.grid_kernels.build(range, c_.grid, true);
    if (!d.grid_kernels.neighbors({range, d.n_max}, c_.grid, c_.rows)) {
      c_.rows.counts.fill32(0, 0u);  // no query (a failed cell list): empty rows, as on the CPU
      c_.rows.rows.fill32(0, 0xffffffffu);
    }
    // 2. Sensing and ATC diffusion of the food estimate, then of the predator's.
    const kernels::Weights w = p_.navigation.weights;
    const DiffusionInputs in{c_.grid.position, c_.grid.active, c_.rows.rows, c_.rows.counts, d.n_max};
    auto diffuse = [&](const kernels::SensingParams& sp, DiffusionBuffers& b) {
      d.diffusion.adapt(sp, b, in);
      d.diffusion.combine(w, b, in);
    };
    diffuse(sim::food_sensing(p_, step), c_.food);
    if (q.active) {
      c_.pred.estimate.copy_column(0, c_.nav.wp_prev, 0), c_.pred.estimate.copy_column(1, c_.nav.wp_prev, 1);
      diffuse(sim::predator_sensing(p_, step, q.x, q.y), c_.pred);
      d.kernels.predator_velocity(1.0 / p_.scene.dt, c_.pred, c_.nav);
    }
    // 3. Group velocity (4.23) from the velocities of the last step.
    d.diffusion.group_adapt(p_.navigation.mu_v, c_.group);
    d.diffusion.combine(w, c_.group, in);
    if (!q.active) {
      // The CPU navigator hands its psi scratch (the group's) to the kernel as v^p, unused then.
      c_.group.psi.copy_column(0, c_.nav.nav, 0), c_.group.psi.copy_column(1, c_.nav.nav, 1);
    }
    // 4. Fish-prey velocity, evasion, new references.
    d.params.predator_theta = q.active ? q.theta : 0.0;
    d.kernels.navigate(d.params, {c_.zoh, c_.food, c_.pred, c_.group, c_.nav, c_.rows, c_.grid});
    current_ = 0;
    d.rows_stale = d.active_stale = true;
    // 5. The predator: its target (nearest active agent, ties by id), captures, its reference.
    std::int64_t captures = 0;
    if (q.active) {
      const bool any = c_.grid.ok;
      const std::int32_t target = any ? d.grid_kernels.nearest(c_.grid, true, q.x, q.y) : -1;
      if (any)
        captures = d.kernels.captures(c_.zoh, c_.grid.active, c_.nav, q.x, q.y, p_.predator.capture_radius,
                                      p_.predator.remove_captured);
      double tx = 0.0, ty = 0.0;
      if (target >= 0) {
        c_.zoh.plant.download(0, static_cast<std::size_t>(target), std::span<double>(&tx, 1));
        c_.zoh.plant.download(1, static_cast<std::size_t>(target), std::span<double>(&ty, 1));
      }
      sim::predator_reference(p_, step, target, tx, ty, q);
    }
    return captures;
  }
  int advance(int k, bool first) override {
    ctx_->make_current();
    const int flagged = zoh_.run(control_, c_.zoh, k, first, !state_.delta_x.empty());
    current_ = 0;
    poll_rows(false);  // the run read its result back: the copies queued before it have landed
    // The predator is one UAV that the fleet's kernels never write: its substeps run here on the
    // host mirror, with the CPU backend's code (sim/substeps.hpp).
    sim::predator_substeps(state_.predator, control_, k, flagged);
    return flagged;
  }
  std::optional<sim::FlaggedAgent> first_flag() override {
    if (!(current_ & kFlags)) {
      // One value comes back: the lowest flagged agent (the flag bytes only when there is one).
      ctx_->make_current();
      first_flag_.set("n", static_cast<std::uint32_t>(state_.n));
      c_.zoh.flags.bind(0), first_.bind(1);
      if (first_index(first_flag_, (state_.n + 3) / 4) == kNone) return std::nullopt;
      c_.zoh.flags.download_bytes(0, state_.flags);
      current_ |= kFlags;
    }
    return sim::first_flagged_agent(std::span<const std::uint8_t>(state_.flags).first(state_.n));
  }
  std::optional<sim::NonFinite> first_non_finite() override {
    if (current_ != kAll) {
      // The guard runs every step: on the device, one value back; the full readback (and the CPU's
      // report of column and value) only when an agent holds a non-finite value.
      ctx_->make_current();
      guard_.set("n", static_cast<std::uint32_t>(state_.n));
      guard_.set("stride", static_cast<std::uint32_t>(c_.zoh.plant.stride()));
      c_.zoh.plant.bind(0), c_.zoh.reference.bind(1), c_.zoh.drive.bind(2), c_.zoh.inputs.bind(3);
      if (nav_) {
        c_.food.estimate.bind(4), c_.pred.estimate.bind(5), c_.group.estimate.bind(6), c_.group.velocity.bind(7);
        c_.nav.nav.bind(8), c_.nav.wp_prev.bind(9);
      }
      first_.bind(10);
      if (first_index(guard_, state_.n) == kNone) return sim::find_non_finite_predator(state_.predator);
    }
    return sim::find_non_finite(state());
  }
  const sim::FleetState& state() override {
    bring(kAll);
    return state_;
  }
  const sim::FleetState& frame_state(const sim::FrameNeeds& needs) override {
    bring(kPlant | kMode | (needs.speeds ? kInputs : 0u) | (needs.references ? kReference : 0u) |
          (needs.estimates ? kEstimates : 0u));
    return state_;
  }
  // The predator is one UAV the host steps (advance): no readback.
  const sim::PredatorState& predator() override { return state_.predator; }
  const sim::RowSnapshot& snapshot_rows(std::int64_t step, double t, sim::RowNeeds needs) override {
    ctx_->make_current();
    // predator.csv alone (the predator lives on the host), or before GL 4.4: a copy on the host.
    if (!needs.agents || !ReadbackBuffer::supported()) return Backend::snapshot_rows(step, t, needs);
    // The row columns straight from the state buffers into client memory, on the device; the
    // output thread waits for the fence (poll_rows fulfils the promise), the run steps on.
    using R = sim::RowSnapshot;
    poll_rows(true);  // the caller is done with the last snapshot; its copy has landed anyway
    const std::size_t n = state_.n, cols = needs.estimates && nav_ ? R::kColumns : R::kPlainColumns;
    const std::size_t mode_bytes = (n + 3) / 4 * 4, bytes = cols * n * 8 + mode_bytes;
    if (!rows_ || rows_->size() != bytes) rows_ = std::make_unique<ReadbackBuffer>(bytes);
    // The device column of each row column, in the schema's order (sim/output_schema.hpp): a state
    // column added there needs its buffer here, or this does not compile.
    const std::pair<const ColumnBuffer*, std::size_t> from[] = {
        {&c_.zoh.plant, 0},     {&c_.zoh.plant, 1},     {&c_.zoh.plant, 2},     {&c_.zoh.inputs, 0},
        {&c_.zoh.inputs, 1},    {&c_.zoh.reference, 0}, {&c_.zoh.reference, 1}, {&c_.zoh.reference, 2},
        {&c_.zoh.drive, 0},     {&c_.zoh.drive, 1},     {&c_.food.estimate, 0}, {&c_.food.estimate, 1},
        {&c_.pred.estimate, 0}, {&c_.pred.estimate, 1}};
    static_assert(std::size(from) == R::kColumns, "a row column without its device buffer");
    snap_ = {};
    for (std::size_t k = 0; k < cols; ++k) {
      from[k].first->copy_to(from[k].second, rows_->id(), k * n * 8, n * 8);
      snap_.col[k] = {reinterpret_cast<const double*>(rows_->data() + k * n * 8), n};
    }
    c_.zoh.modes.copy_to(0, rows_->id(), cols * n * 8, mode_bytes);  // bytes packed four to a word
    snap_.mode = {rows_->data() + cols * n * 8, n};
    rows_->fence();
    snap_.step = step, snap_.t = t, snap_.n = n, snap_.predator = state_.predator;
    rows_ready_ = std::promise<void>();
    snap_.ready = rows_ready_.get_future().share();
    rows_pending_ = true;
    ++async_snapshots_;
    return snap_;
  }
  void finish_snapshots() override {
    ctx_->make_current();
    poll_rows(true);
  }
  sim::NeighborLists neighbors() override {
    if (!nav_) return {};
    DeviceNavigation& d = *nav_;
    if (d.rows_stale) {
      ctx_->make_current();
      c_.rows.rows.download(0, std::span<std::int32_t>(d.host_rows));
      c_.rows.counts.download_bytes(0, d.host_counts);
      d.rows_stale = false;
    }
    return {d.host_rows, d.host_counts};
  }
  sim::StepMetrics metrics(std::int64_t step, double t, std::int64_t captures) override {
    if (nav_) {
      if (auto m = device_metrics(step, t, captures)) return *m;
    }
    bring(kPlant | kReference | kInputs | kMode);  // what cpu_metrics reads of the agents
    const sim::FleetState& s = state_;
    sim::MetricsInput in{.p = p_, .s = s, .neighbors = {}, .grid = {}, .step = step, .t = t, .captures = captures};
    if (nav_) {
      DeviceNavigation& d = *nav_;
      in.neighbors = neighbors().ids;
      if (d.active_stale) {
        ctx_->make_current();
        c_.grid.active.download_bytes(0, d.host_active);
        d.active_stale = false;
      }
      // As the CPU backend: a cell list of the current positions and the last step's active mask.
      in.grid = d.host_grid.build(p_.navigation.range, s.x, s.y, d.host_active);
    }
    return sim::cpu_metrics(in);
  }
  void restore(const sim::FleetState& state, std::span<const std::int32_t> neighbor_ids,
               std::span<const std::uint8_t> neighbor_counts) override {
    ctx_->make_current();
    finish_snapshots();
    state_ = state;
    upload();
    if (nav_) {
      DeviceNavigation& d = *nav_;
      std::copy(neighbor_ids.begin(), neighbor_ids.end(), d.host_rows.begin());
      std::copy(neighbor_counts.begin(), neighbor_counts.end(), d.host_counts.begin());
      c_.rows.rows.upload(0, std::span<const std::int32_t>(d.host_rows));
      c_.rows.counts.upload_bytes(0, d.host_counts);
    }
    current_ = kAll;
  }
  std::size_t bytes() const override {
    std::size_t b = state_.bytes() + c_.bytes();
    if (nav_) b += nav_->host_grid.bytes() + nav_->host_rows.size() * 4 + nav_->host_counts.size() * 2;
    return b;
  }

 private:
  static constexpr std::uint32_t kNone = 0xffffffffu;
  // Runs `program` (bound, with first_ bound) over `items` and reads back its atomicMin result.
  std::uint32_t first_index(const ComputeProgram& program, std::size_t items) {
    first_.fill32(0, kNone);
    program.dispatch(items, kFrameLocalSize);
    std::uint32_t first = kNone;
    first_.download(0, std::span<std::uint32_t>(&first, 1));
    return first;
  }

  // Every column of the host mirror to the device.
  void upload() {
    c_.zoh.upload(state_.zoh_view());
    if (!nav_) return;
    DeviceNavigation& d = *nav_;
    const sim::FleetState& s = state_;
    c_.food.estimate.upload(0, std::span<const double>(s.wf_x)),
        c_.food.estimate.upload(1, std::span<const double>(s.wf_y));
    c_.pred.estimate.upload(0, std::span<const double>(s.wp_x)),
        c_.pred.estimate.upload(1, std::span<const double>(s.wp_y));
    c_.group.estimate.upload(0, std::span<const double>(s.vg_x)),
        c_.group.estimate.upload(1, std::span<const double>(s.vg_y));
    c_.group.velocity.upload(0, std::span<const double>(s.v_x)),
        c_.group.velocity.upload(1, std::span<const double>(s.v_y));
    c_.nav.nav.upload(2, std::span<const double>(s.evade_x0)),
        c_.nav.nav.upload(3, std::span<const double>(s.evade_y0));
    c_.nav.wp_prev.upload(0, std::span<const double>(s.wp_prev_x));
    c_.nav.wp_prev.upload(1, std::span<const double>(s.wp_prev_y));
    c_.nav.caught.upload_bytes(0, s.caught);
    c_.rows.rows.fill32(0, 0xffffffffu);
    c_.rows.counts.fill32(0, 0u);
    c_.grid.active.fill32(0, 0x01010101u);  // before the first step every agent counts (host_active)
    std::fill(d.host_rows.begin(), d.host_rows.end(), -1);
    std::fill(d.host_counts.begin(), d.host_counts.end(), std::uint8_t{0});
    std::fill(d.host_active.begin(), d.host_active.end(), std::uint8_t{1});
    d.rows_stale = d.active_stale = false;
  }
  // cpu_metrics on the device (gpu/shaders/metrics.comp): the cell list of the current positions
  // and the last step's active mask, built in the navigation's buffers (the next step builds its
  // own), then the blocks' partials, read back and combined by the CPU's code. nullopt for a
  // failed cell list (the host path then runs the CPU's plain pair loop).
  std::optional<sim::StepMetrics> device_metrics(std::int64_t step, double t, std::int64_t captures) {
    ctx_->make_current();
    DeviceNavigation& d = *nav_;
    const std::size_t n = state_.n;
    c_.zoh.plant.copy_column(0, c_.grid.position, 0), c_.zoh.plant.copy_column(1, c_.grid.position, 1);
    d.grid_kernels.build(p_.navigation.range, c_.grid, true);
    if (!c_.grid.ok) return std::nullopt;
    std::uint32_t entries = 0;
    c_.grid.start.download(0, c_.grid.table, std::span<std::uint32_t>(&entries, 1));
    const std::size_t agent_blocks = kernels::block_count(n), entry_blocks = kernels::block_count(entries);
    constexpr std::size_t kFields = sim::kMetricsPartialFields.size();
    c_.parts.reshape(1, column_stride((agent_blocks + entry_blocks) * kFields), 8);
    const double safety = p_.metrics.safety_distance, reach = p_.food.reach_radius;
    const sim::PredatorState& q = state_.predator;
    for (const ComputeProgram& m : d.metrics) {
      m.set("n", static_cast<std::uint32_t>(n));
      m.set("stride", static_cast<std::uint32_t>(c_.zoh.plant.stride()));
      m.set("entries", entries);
      m.set("entry_stride", static_cast<std::uint32_t>(c_.grid.entry_pos.stride()));
      m.set("table", static_cast<std::uint32_t>(c_.grid.table));
      m.set("log2_table", static_cast<std::int32_t>(c_.grid.log2_table));
      m.set("inv_cell", c_.grid.inv_cell);
      m.set("block_size", static_cast<std::uint32_t>(kernels::kBlock));
      m.set("n_max", static_cast<std::uint32_t>(d.n_max));
      m.set("range", p_.navigation.range), m.set("safety2", safety * safety);
      m.set("spacing", p_.navigation.spacing), m.set("epsilon", p_.metrics.epsilon);
      m.set("food_x", p_.food.x), m.set("food_y", p_.food.y), m.set("reach2", reach * reach);
      m.set("predator", q.active ? 1 : 0), m.set("predator_x", q.x), m.set("predator_y", q.y);
    }
    c_.zoh.plant.bind(0), c_.zoh.reference.bind(1), c_.zoh.inputs.bind(2), c_.zoh.modes.bind(3);
    c_.grid.start.bind(4), c_.grid.entry_pos.bind(5), c_.grid.entry_int.bind(6), c_.rows.rows.bind(7);
    c_.parent.bind(8), c_.entry_pairs.bind(9), c_.parts.bind(10);
    d.metrics[0].set("blocks", static_cast<std::uint32_t>(agent_blocks));
    d.metrics[0].set("part_offset", 0u);
    d.metrics[0].dispatch(agent_blocks, 64);
    d.metrics[3].dispatch(entries, 64);  // every entry its own set
    d.metrics[1].dispatch(entries, 64);  // pairs and joins
    d.metrics[2].set("blocks", static_cast<std::uint32_t>(entry_blocks));
    d.metrics[2].set("part_offset", static_cast<std::uint32_t>(agent_blocks));
    d.metrics[2].dispatch(entry_blocks, 64);
    std::vector<double> raw((agent_blocks + entry_blocks) * kFields);
    c_.parts.download(0, std::span<double>(raw));
    std::vector<sim::MetricsPartial> parts(agent_blocks + entry_blocks);
    for (std::size_t b = 0; b < parts.size(); ++b) parts[b] = sim::metrics_partial_from(raw.data() + b * kFields);
    const sim::MetricsInput in{
        .p = p_, .s = state_, .neighbors = {}, .grid = {}, .step = step, .t = t, .captures = captures};
    ++device_metrics_;
    return sim::metrics_from_partials(in, std::span(parts).first(agent_blocks), std::span(parts).subspan(agent_blocks));
  }

  // Fulfils the promise of the snapshot in flight once its copies have landed (`block`: waits).
  void poll_rows(bool block) {
    if (!rows_pending_ || !rows_->poll(block)) return;
    rows_ready_.set_value();
    rows_pending_ = false;
  }

  // The parts of the host mirror that readers ask to be current (bits).
  enum Part : unsigned {
    kPlant = 1,
    kReference = 2,
    kInputs = 4,
    kMode = 8,
    kFlags = 16,
    kEstimates = 32,
    kRest = 64,
    kAll = 127
  };
  // Brings `parts` of the host mirror up to date with the device (only those that are not).
  void bring(unsigned parts) {
    const unsigned need = parts & ~current_;
    if (need == 0) return;
    ctx_->make_current();
    sim::FleetState& s = state_;
    const auto columns = [](const ColumnBuffer& b, std::initializer_list<sim::Column<double>*> to) {
      std::size_t c = 0;
      for (sim::Column<double>* col : to) b.download(c++, std::span<double>(*col));
    };
    if (need & kPlant) columns(c_.zoh.plant, {&s.x, &s.y, &s.theta, &s.cos_theta, &s.sin_theta});
    if (need & kReference) columns(c_.zoh.reference, {&s.xd, &s.yd, &s.thetad, &s.cos_thetad, &s.sin_thetad});
    if (need & kInputs) columns(c_.zoh.inputs, {&s.u1, &s.u2, &s.x3});
    if (need & kFlags) c_.zoh.flags.download_bytes(0, s.flags);
    if (nav_ && (need & kMode)) c_.zoh.modes.download_bytes(0, s.mode);  // without navigation: never written
    if (nav_ && (need & kEstimates)) {
      c_.food.estimate.download(0, s.wf_x), c_.food.estimate.download(1, s.wf_y);
      c_.pred.estimate.download(0, s.wp_x), c_.pred.estimate.download(1, s.wp_y);
    }
    if (nav_ && (need & kRest)) download_navigation();
    current_ |= need;
  }
  // The navigation columns the kernels write (beside the substeps' and the estimates), back into
  // the host mirror.
  void download_navigation() {
    sim::FleetState& s = state_;
    c_.zoh.drive.download(0, s.vd), c_.zoh.drive.download(1, s.wd);
    c_.zoh.drive.download(2, s.delta_x), c_.zoh.drive.download(3, s.delta_y);
    c_.group.estimate.download(0, s.vg_x), c_.group.estimate.download(1, s.vg_y);
    c_.group.velocity.download(0, s.v_x), c_.group.velocity.download(1, s.v_y);
    c_.nav.nav.download(2, s.evade_x0), c_.nav.nav.download(3, s.evade_y0);
    c_.nav.wp_prev.download(0, s.wp_prev_x), c_.nav.wp_prev.download(1, s.wp_prev_y);
    c_.nav.caught.download_bytes(0, s.caught);
  }

  const sim::SceneParams& p_;
  std::shared_ptr<GlContext> ctx_;  // the process's one context (the renderer draws in it too)
  sim::FleetState state_;           // the host mirror: current after state(), restore() or construction
  kernels::ControlParams control_;
  ZohKernel zoh_;
  DeviceColumns c_;                        // every device buffer
  std::unique_ptr<DeviceNavigation> nav_;  // null without navigation
  unsigned current_ = kAll;                // Part bits of the host mirror that hold the device's values
  std::unique_ptr<ReadbackBuffer> rows_;   // the row snapshot's client memory (GL 4.4)
  sim::RowSnapshot snap_;
  std::promise<void> rows_ready_;
  bool rows_pending_ = false;
  std::int64_t async_snapshots_ = 0, device_metrics_ = 0;
  static constexpr unsigned kFrameLocalSize = 128;
  ComputeProgram frame_;                // gpu/shaders/frame_instances.comp
  ComputeProgram guard_, first_flag_;   // first_non_finite.comp, first_flag.comp
  ComputeProgram summary_;              // fleet_summary.comp
  mutable ColumnBuffer summary_parts_;  // its block partials, then the total (shaped per call)
  ComputeProgram density_;              // density_splat.comp
  mutable ColumnBuffer density_sums_;   // its low and high words per cell (shaped per call)
  mutable std::int64_t device_density_ = 0;
  ColumnBuffer first_;  // their result
  mutable std::int64_t device_frames_ = 0;
};

}  // namespace

std::uint64_t device_bytes_per_agent(const sim::SceneParams& p) {
  // Measured, not guessed: the buffers of a small fleet, per agent (just above a power of two, where
  // the cell list's table is widest), plus the padding of a column.
  constexpr std::size_t kProbe = 1025;
  DeviceColumns c;
  c.reshape(kProbe, static_cast<std::size_t>(p.navigation.n_max), p.navigation.enabled);
  return (c.bytes() + kProbe - 1) / kProbe;
}

std::unique_ptr<sim::Backend> make_gpu_backend(const sim::SceneParams& p, sim::FleetState initial) {
  if (const auto why = gpu_backend_refusal(p)) throw sim::SceneError(*why);
  return std::make_unique<GpuBackend>(p, std::move(initial));
}

void register_gpu_backend() { sim::register_backend(sim::BackendKind::kGpu, &make_gpu_backend); }

}  // namespace shoal::gpu
