#pragma once
// Plain O(N^2) references for the cell-list queries: the peers that tests and benchmarks compare
// grid.hpp and neighbors.hpp against. Same distance formula (d2 = dx*dx + dy*dy, dx = x_j - q_x)
// and the same inclusive test d2 <= r^2, so the answers must agree exactly.
#include <cstddef>
#include <cstdint>
#include <span>

namespace shoal::kernels {

/// Points of a reference query; id = index; active empty = all agents, else nonzero = present.
struct ReferencePoints {
  std::span<const double> x, y;          ///< positions, m
  std::span<const std::uint8_t> active;  ///< optional mask
};

/// Brute-force neighbors(): row k = up to n_max nearest active others within radius (m) by (d2, id),
/// unused slots -1; count[k] = 0 for inactive k. n_max <= 255; neighbors.size() >= n * n_max.
void neighbors_reference(const ReferencePoints& pts, double radius, std::size_t n_max,
                         std::span<std::int32_t> neighbors, std::span<std::uint8_t> count);

/// Brute-force for_each_within(): writes the ids of active agents with d2 <= radius^2 from (qx, qy)
/// in ascending id order (at most out.size()); returns how many there are in all.
std::size_t within_reference(const ReferencePoints& pts, double qx, double qy, double radius,
                             std::span<std::int32_t> out);

/// Brute-force nearest(): the active agent other than exclude_id minimising (d2, id); -1 if none.
std::int32_t nearest_reference(const ReferencePoints& pts, double qx, double qy, std::int32_t exclude_id = -1);

}  // namespace shoal::kernels
