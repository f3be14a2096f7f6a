#pragma once
// Neighbourhoods N_k of docs/model.md s3: for each agent, up to n_max nearest other agents within the
// communication range R, ordered by (squared distance, id) so that any sum over them is the same
// whatever the thread count or memory order. Runs on a GridView built this navigation step.
#include <cstddef>
#include <cstdint>
#include <span>

#include "kernels/grid.hpp"
#include "kernels/isa.hpp"

namespace shoal::kernels {

/// Largest n_max a neighbour row can hold (the count is one byte).
inline constexpr std::size_t kMaxNearest = 255;

/// Neighbour query parameters.
struct NeighborParams {
  double radius = 6.0;    ///< communication range R, m; >= 0, inclusive (d <= R)
  std::size_t n_max = 6;  ///< N_max: neighbours kept per agent, <= kMaxNearest
};

/// Outputs, indexed by agent id; n = count.size() agents (the grid's input size).
struct NeighborView {
  /// out: n * n_max ids; row k lists k's neighbours by (d^2, id), self excluded, unused slots -1.
  std::span<std::int32_t> neighbors;
  std::span<std::uint8_t> count;  ///< out: number of valid ids in each row (0 for inactive agents)
  /// optional out: kFlagNeighborOverflow OR-ed into every agent when n_max > kMaxNearest.
  std::span<std::uint8_t> flags;
};

/// Fills the rows of the grid entries [begin, end) (sorted order, not ids: neighbouring queries
/// then read the same cells). More than n_max candidates is normal: the nearest n_max are kept.
void neighbors_range(const NeighborParams& p, const GridView& g, const NeighborView& v, std::size_t begin,
                     std::size_t end);

/// neighbors_range compiled for one instruction set (kernels/isa.hpp; tests compare the copies
/// bitwise); an unsupported one runs the best supported copy.
void neighbors_range_isa(SimdIsa isa, const NeighborParams& p, const GridView& g, const NeighborView& v,
                         std::size_t begin, std::size_t end);

/// The previous query (round 4: candidates copied per window, scalar compaction and ranking; the
/// AVX-512 copy of neighbors_range_isa runs the lane query instead for n_max <= 8). Kept as the
/// benchmarks' before and a second reference in the tests; same rows.
void neighbors_range_round4_isa(SimdIsa isa, const NeighborParams& p, const GridView& g, const NeighborView& v,
                                std::size_t begin, std::size_t end);

/// Fills every agent's row on the OpenMP team; agents absent from the grid (inactive) get count 0.
/// Precondition: neighbors.size() >= count.size() * n_max, flags empty or count.size().
void neighbors(const NeighborParams& p, const GridView& g, const NeighborView& v);

}  // namespace shoal::kernels
