#pragma once
// The navigation step of the fleet (thesis ch. 4), in its fixed order: cell list and neighbours,
// sensing and ATC diffusion of the food and predator estimates, group velocity, the fish-prey
// velocity with evasion decisions and new references, then the predator: captures and its
// reference (4.34).
#include <cstdint>
#include <optional>
#include <span>

#include "kernels/diffusion.hpp"
#include "kernels/navigation.hpp"
#include "scene/scene.hpp"
#include "sim/column.hpp"
#include "sim/fleet_parts.hpp"
#include "sim/fleet_state.hpp"
#include "sim/grid_buffers.hpp"

namespace shoal::sim {

/// The predator's estimate w^n of its target (4.34) [choice]: one ATC adapt step (4.4) of its own
/// measurement (4.5)-(4.7) of the target at (tx, ty), m, keyed by (scene seed, step); `restart`
/// (a new target) starts it from the predator's position. Writes q.wn_x, q.wn_y.
void update_target_estimate(const SceneParams& p, std::int64_t step, double tx, double ty, bool restart,
                            PredatorState& q);

/// The predator's reference (4.34) once its target is known: `target` (-1: none) at (tx, ty),
/// `retarget` when it changed this step; sets q.target, its estimate and its reference. Shared by
/// predator_step and the GPU backend, which finds the target on the device.
void predator_reference(const SceneParams& p, std::int64_t step, std::int64_t target, double tx, double ty,
                        PredatorState& q);

/// The captures of a predator at (qx, qy) on the cell list g of this step's active agents: the
/// capture rule (kernels/capture_agent.hpp) for each within predator.capture_radius, on the
/// columns `caught` and `mode`. `counted` (empty: every agent) marks the agents this part of a
/// split fleet counts and changes (an MPI rank's owned agents; a ghost is its owner's). Returns
/// the new captures.
std::int64_t capture_agents(const SceneParams& p, const kernels::GridView& g, double qx, double qy,
                            std::span<std::uint8_t> caught, std::span<std::uint8_t> mode,
                            std::span<const std::uint8_t> counted = {});

/// The predator's part of navigation step `step`, after the fleet's, on the cell list g of s's
/// active agents: its target (the nearest active agent by the true positions, ties by id), the
/// captures (capture_agents), then its reference (predator_reference). `ids`: the global ids of
/// s's agents (empty: the index); `counted` as for capture_agents; `parts` (null: s is the whole
/// fleet) reduces the target and the captures over the parts of a split fleet. Returns the new
/// captures of the whole fleet.
std::int64_t predator_step(const SceneParams& p, FleetState& s, const kernels::GridView& g, std::int64_t step,
                           std::span<const std::uint64_t> ids = {}, std::span<const std::uint8_t> counted = {},
                           FleetParts* parts = nullptr);

/// The fish-prey parameters of scene p (predator_theta left 0: the step sets it).
kernels::NavigationParams navigation_params(const SceneParams& p);
/// The sensing of the food estimate's diffusion (4.5)-(4.7) at navigation step `step`.
kernels::SensingParams food_sensing(const SceneParams& p, std::int64_t step);
/// The sensing of the predator estimate's diffusion at step `step`, the predator at (qx, qy).
kernels::SensingParams predator_sensing(const SceneParams& p, std::int64_t step, double qx, double qy);

/// Owns the scratch of the navigation kernels and runs them in the fixed order of a step.
class Navigator {
 public:
  /// Sizes the scratch for n agents.
  Navigator(const SceneParams& p, std::size_t n);
  /// Re-sizes the scratch for n agents in place, reusing its memory (the MPI domains' agent count
  /// changes every step); the neighbour rows are reset (-1, counts 0, all active).
  void resize(std::size_t n);
  /// Navigation step `step`: updates estimates, modes, fish-prey velocities and references in s;
  /// counts new captures into `captures`. One part of a split fleet (an MPI domain: its agents
  /// plus ghosts, their global ids set by set_agent_ids) passes the agents it counts captures of
  /// and its `parts` (predator_step).
  void navigate(FleetState& s, std::int64_t step, std::int64_t& captures, std::span<const std::uint8_t> counted = {},
                FleetParts* parts = nullptr);
  /// Steps 1-4 of navigate (everything but the predator's step); returns the cell list built on
  /// this step's positions.
  kernels::GridView navigate_fleet(FleetState& s, std::int64_t step);
  /// Global ids of the agents of the state navigate reads (keys their noise); empty: the index.
  void set_agent_ids(std::span<const std::uint64_t> ids) { ids_ = ids; }
  /// Neighbour lists of the last step: n_max entries per agent, -1 = none.
  std::span<const std::int32_t> neighbors() const { return neighbors_; }
  /// Neighbour counts of the last step.
  std::span<const std::uint8_t> counts() const { return count_; }
  /// The cell list of s's current positions with the last step's active mask (what the metrics
  /// read), built in the navigation's scratch. It is held until positions_moved(): the next
  /// navigate reuses it instead of building the same list again when no agent was captured in
  /// between (a cell list is a pure function of the positions and the mask, so the bits are the
  /// same).
  kernels::GridView current_grid(const FleetState& s);
  /// The positions changed (substeps, a restored checkpoint): a held cell list is stale.
  void positions_moved() { held_.reset(); }
  /// Active mask of the last step (1 = not captured).
  std::span<const std::uint8_t> active() const { return active_; }
  /// Bytes of scratch held.
  std::size_t bytes() const;
  /// Puts back the neighbour lists of a checkpoint (sizes already checked against this fleet).
  void restore(std::span<const std::int32_t> neighbors, std::span<const std::uint8_t> counts);

 private:
  // Adapt and combine of one estimate, (wx, wy); the predator's also keeps the estimate it
  // replaces (wp_prev) and the predator velocity (4.33) from the change.
  void diffuse(FleetState& s, const kernels::SensingParams& sp, Column<double>& wx, Column<double>& wy, bool predator);

  const SceneParams& p_;
  kernels::Weights weights_;
  kernels::NavigationParams nav_;
  GridBuffers grid_;
  std::optional<kernels::GridView> held_;  // current_grid's list, until the positions move
  Column<std::int32_t> neighbors_;
  Column<std::uint8_t> count_, active_;
  Column<double> psi_;                  // intermediate psi of the diffusion pass running now, (x, y) pairs
  Column<double> vp_x_, vp_y_;          // predator velocity estimates (4.33)
  std::span<const std::uint64_t> ids_;  // global ids (empty: index = id)
};

}  // namespace shoal::sim
