#pragma once
// The backend seam: what runs a step. The run loop (run/run.cpp) and Simulation talk to the
// fleet only through this interface; a backend owns the state wherever it lives (CPU memory for
// CpuBackend, GPU buffers for gpu::GpuBackend, the ranks of an MPI decomposition for
// mpi::MpiBackend) and hands it out as a read-only FleetState (a readback for a backend whose
// state lives elsewhere). See docs/architecture.md.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "kernels/fleet_summary.hpp"
#include "scene/scene.hpp"
#include "sim/fleet_state.hpp"
#include "sim/frame.hpp"
#include "sim/metrics.hpp"
#include "sim/row_snapshot.hpp"

namespace shoal::sim {

/// The lowest-id agent whose kernel raised a flag in the last call (kernels::Flag bits).
struct FlaggedAgent {
  std::size_t agent = 0;
  std::uint8_t flags = 0;
};

/// The first non-finite value of the state: lowest agent id, then the registry's column order
/// (so the report does not depend on the thread count or the backend).
struct NonFinite {
  std::string column;
  std::int64_t agent = -1;  ///< -1: the predator
  double value = 0;
};

/// The numerical guard on a state in host memory: the first non-finite value, lowest agent id
/// first, then the registry's column order, then the predator's fields.
std::optional<NonFinite> find_non_finite(const FleetState& s);
/// The predator's part of find_non_finite alone (nullopt when it is inactive or finite).
std::optional<NonFinite> find_non_finite_predator(const PredatorState& q);

/// The index of the first nonzero flag (nullopt: none). It runs after every navigation step on one
/// thread: chunks are OR-ed in vector lanes and only a chunk with a flag is scanned byte by byte.
std::optional<std::size_t> first_flagged(std::span<const std::uint8_t> flags);
/// first_flagged's agent and its flags (what Backend::first_flag reports for a host flag column).
std::optional<FlaggedAgent> first_flagged_agent(std::span<const std::uint8_t> flags);

/// The neighbour lists of the last navigation step (what checkpoints save and renderers draw).
struct NeighborLists {
  std::span<const std::int32_t> ids;     ///< n_max entries per agent, -1 = none
  std::span<const std::uint8_t> counts;  ///< entries used per agent
};

/// Agent poses that live in device memory (the GPU backend's state buffers), for a renderer that
/// draws from there with no readback. The renderer and the backend share one GL context.
class DeviceAgents {
 public:
  virtual ~DeviceAgents() = default;
  /// Writes the n agents' instances {float x - cx, y - cy, cos theta, sin theta; RGBA8 colour of
  /// the agent's mode (colors[0..2] for modes 0..2, colors[3] otherwise)} into the GL buffer
  /// object `buffer` (20 bytes each; the caller sized it) of the current context, ready to draw.
  virtual void write_instances(unsigned buffer, double cx, double cy, const std::uint32_t colors[4]) const = 0;
  /// The agents' summary for the cameras (sim::summarize's bits), computed on the device: a
  /// predator at (px, py) when `predator`, agents of interest within near2 of it.
  virtual kernels::SummaryPart summarize(bool predator, double px, double py, double near2) const = 0;
  /// The video density field's fixed-point sums of the live agents (render/density.hpp's
  /// splat_sums, the same integers), computed on the device: cols x rows cells of 1 / inv_cell
  /// px, row-major from the top, over a frame of half size (half_w, half_h) px centred on
  /// (cx, cy) at ppm pixels per metre.
  virtual std::vector<std::uint64_t> splat_density(double cx, double cy, double ppm, double half_w, double half_h,
                                                   double inv_cell, int cols, int rows) const = 0;
};

/// Runs the steps of one scene. Implementations: CpuBackend (sim/cpu_backend.hpp).
class Backend {
 public:
  virtual ~Backend() = default;

  /// Name recorded in run.json ("cpu").
  virtual std::string_view name() const = 0;
  /// What run.json records about where the step runs, as (key, value) pairs in order, under
  /// "backend_device" (the GPU backend: GL_RENDERER, GL_VERSION, the driver); none by default.
  virtual std::vector<std::pair<std::string, std::string>> describe() const { return {}; }

  /// The navigation step (ch. 4) that opens navigation step `step`: neighbours, sensing and
  /// diffusion, fish-prey velocities, evasion, new references, captures and the predator's
  /// reference. Returns the captures it counted. Precondition: the scene has navigation.
  virtual std::int64_t navigate(std::int64_t step) = 0;

  /// Advances every agent and the predator by k control substeps of h (k >= 1, never past the end
  /// of the navigation step); `first`: these open a navigation step. Returns the first of the k
  /// substeps (0-based) in which an agent raised a flag (that agent stops there), or -1.
  virtual int advance(int k, bool first) = 0;

  /// The lowest-id agent with a flag raised, if any.
  virtual std::optional<FlaggedAgent> first_flag() = 0;
  /// The first non-finite value in the state (the numerical guard), if any.
  virtual std::optional<NonFinite> first_non_finite() = 0;

  /// The whole state, read-only, as of the last call (a readback where the state lives elsewhere).
  virtual const FleetState& state() = 0;
  /// The state with at least what a frame `needs` current (poses and modes always; a readback of
  /// those columns alone where the state lives elsewhere). The same as state() by default.
  virtual const FleetState& frame_state(const FrameNeeds& needs) {
    (void)needs;
    return state();
  }
  /// The predator alone (predator.csv's rows): a backend whose agents live elsewhere (MPI ranks)
  /// serves it without gathering the fleet.
  virtual const PredatorState& predator() { return state().predator; }
  /// The neighbour lists of the last navigation step (empty without navigation).
  virtual NeighborLists neighbors() = 0;

  /// What `needs` asks of the current instant (navigation step `step`, time t) for the output
  /// thread, without waiting for it where the state lives elsewhere: its `ready` says when it is
  /// there. Valid until the next call, which the caller makes only once it is done with this one.
  /// By default a copy of state() (of predator() alone without the agents).
  virtual const RowSnapshot& snapshot_rows(std::int64_t step, double t, RowNeeds needs);
  /// Makes every snapshot handed out ready (waits for the copies in flight); called on the run's
  /// thread before it waits for the output thread. Nothing to do by default.
  virtual void finish_snapshots() {}

  /// Metrics of the current state (docs/model.md s9) at navigation step `step`, time t, with `captures`
  /// so far; the result does not depend on the thread count.
  virtual StepMetrics metrics(std::int64_t step, double t, std::int64_t captures) = 0;

  /// Replaces the state and neighbour lists with a checkpoint's (sizes already checked).
  virtual void restore(const FleetState& state, std::span<const std::int32_t> neighbor_ids,
                       std::span<const std::uint8_t> neighbor_counts) = 0;

  /// The agents' poses on a device, when they live there (the GPU backend); nullptr by default.
  virtual const DeviceAgents* device_agents() { return nullptr; }
  /// The host copy of the state without a readback: the predator is current, the agents' columns
  /// are those of the last readback where device_agents() holds them. The same as state() by default.
  virtual const FleetState& host_state() { return state(); }
  /// Bytes of memory the backend holds for the fleet.
  virtual std::size_t bytes() const = 0;

 private:
  HostRows host_rows_;  // snapshot_rows's default
};

/// Makes a backend other than the CPU one from the scene and its initial state; registered by a
/// layer above sim (gpu/ registers the GPU backend), since sim cannot depend on it.
using BackendMaker = std::unique_ptr<Backend> (*)(const SceneParams& p, FleetState initial);

/// Registers the maker of scene.backend = `kind` (replacing an earlier one); for kCpu it replaces
/// CpuBackend (mpi/ registers its decomposition under mpirun).
void register_backend(BackendKind kind, BackendMaker make);

/// The backend the scene asks for, with the scene's initial state. Throws SceneError when
/// scene.backend names a backend this program was built or started without.
std::unique_ptr<Backend> make_backend(const Scene& scene);

}  // namespace shoal::sim
