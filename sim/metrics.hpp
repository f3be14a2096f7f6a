#pragma once
// Metrics of one navigation step (docs/model.md s9), written as one row of metrics.csv.
#include <cstdint>
#include <limits>
#include <span>
#include <string_view>

#include "kernels/grid.hpp"
#include "kernels/isa.hpp"
#include "scene/scene.hpp"
#include "sim/fleet_state.hpp"

namespace shoal::sim {

/// One row of metrics.csv (its columns: kMetricsColumns, sim/output_schema.hpp). Distances in m; NaN where a metric
/// does not apply (no food, no pairs).
struct StepMetrics {
  std::int64_t step = 0;
  double t = 0;                   ///< s
  double centroid_food_dist = 0;  ///< distance of the fleet centroid to the food
  double reach_fraction = 0;      ///< agents within food.reach_radius of the food
  double min_pair_dist = 0;       ///< minimum pairwise distance
  std::int64_t close_pairs = 0;   ///< pairs closer than metrics.safety_distance
  double spacing_error = 0;       ///< mean | |x_l - x_k| - r | over neighbour pairs
  double spacing_in_band = 0;     ///< fraction of neighbour pairs with r - eps <= |x_l - x_k| <= r + eps (4.16)
  std::int64_t components = 0;    ///< connected components of the range-R graph
  double polarization = 0;        ///< |sum v_k| / sum |v_k|, v_k = u1 (cos, sin)
  std::int64_t forage = 0, evade = 0, captured = 0;  ///< agents per mode
  double min_predator_dist = 0;                      ///< minimum agent-predator distance
  std::int64_t captures = 0;                         ///< captures so far
  double rms_zx = 0, rms_zy = 0, rms_ztheta = 0;     ///< RMS tracking errors (5.15), m, m, rad
};

/// What the CPU metrics read: the state, the neighbour rows of the last navigation step and a
/// cell list of the current positions (cells of side R, captured agents left out; ok == false
/// without navigation: pairs then come from the plain double loop).
struct MetricsInput {
  const SceneParams& p;
  const FleetState& s;
  std::span<const std::int32_t> neighbors;  ///< stride n_max; may be empty
  kernels::GridView grid;
  std::int64_t step = 0;
  double t = 0;  ///< s
  std::int64_t captures = 0;
};

/// One block's partial results of the metrics' reduction: a block of kernels::kBlock agents (id
/// order: modes, centroid, reach, polarisation, tracking errors, predator distance, spacing over
/// the neighbour rows) or of grid entries (cell order: pairs within R, components' roots).
/// Its fields as the GPU packs them: kMetricsPartialFields (sim/output_schema.hpp).
struct MetricsPartial {
  double cx = 0, cy = 0, vx = 0, vy = 0, vsum = 0, zx2 = 0, zy2 = 0, zt2 = 0;
  double min_pred2 = std::numeric_limits<double>::infinity(), min_pair2 = std::numeric_limits<double>::infinity();
  double spacing_sum = 0;
  std::int64_t reached = 0, active = 0, forage = 0, evade = 0, captured = 0, close = 0, spacing_pairs = 0, roots = 0;
  std::int64_t in_band = 0;
};

/// The metrics row from the blocks' partials, combined in order (every agent block, then every
/// entry block): what cpu_metrics ends with, and what the GPU backend's device metrics end with.
StepMetrics metrics_from_partials(const MetricsInput& in, std::span<const MetricsPartial> agent_blocks,
                                  std::span<const MetricsPartial> entry_blocks);

/// The metrics of one instant on the CPU. Sums run over fixed blocks combined in block order, so
/// the result does not depend on the thread count.
StepMetrics cpu_metrics(const MetricsInput& in);

/// cpu_metrics with the pair pass of one instruction set (kernels/isa.hpp): kAvx512 tests 8
/// partners per step, the others the scalar loop; bitwise the same row (tests compare them).
StepMetrics cpu_metrics_isa(const MetricsInput& in, kernels::SimdIsa isa);

class Simulation;
/// The metrics of the simulation's current state (Simulation::metrics; kept for the tests and
/// benchmarks that call it by this name).
StepMetrics compute_metrics(Simulation& sim);

}  // namespace shoal::sim
