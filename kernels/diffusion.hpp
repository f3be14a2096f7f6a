#pragma once
// Adapt-then-combine diffusion (4.4) of the food and predator estimates from noisy measurements
// (4.5)-(4.7), and the diffusion of the group velocity (4.23). Two passes per estimate: adapt
// writes every agent's intermediate psi_k, combine reads the neighbours' psi_l. psi is stored as
// (x, y) pairs, psi[2k] and psi[2k + 1]: the combine reads both components of a neighbour at once,
// from one cache line where two columns would take two.
#include <cstddef>
#include <cstdint>
#include <span>

#include "kernels/isa.hpp"
#include "kernels/random.hpp"

namespace shoal::kernels {

/// Combination weights a_lk of (4.3).
enum class Weights : std::uint8_t {
  kUniform = 0,     ///< [choice, docs/model.md s3] a_lk = 1 / |N_k| over N_k (self included)
  kMetropolis = 1,  ///< a_lk = 1 / max(|N_k|, |N_l|) for l != k, a_kk = 1 - sum of the others
};

/// Measurement and adaptation parameters of one estimate.
struct SensingParams {
  std::uint64_t seed = 1;
  std::uint64_t step = 0;                            ///< navigation step index (keys the noise)
  Stream direction_stream = Stream::kFoodDirection;  ///< stream of n^u
  Stream distance_stream = Stream::kFoodDistance;    ///< stream of n^d
  double noise_u = 0.0;                              ///< std dev of each component of n^u, 1
  double noise_d = 0.0;                              ///< std dev of n^d, m
  double mu = 1.0;                                   ///< step size mu_k of (4.4)
  double target_x = 0, target_y = 0;                 ///< true target w^o, m
};

/// Columns of the adapt pass.
struct AdaptView {
  std::span<const double> x, y;          ///< agent positions x_k, m
  std::span<const double> wx, wy;        ///< current estimates w_{k,i-1}, m
  std::span<const std::uint8_t> active;  ///< nonzero = agent takes part
  std::span<double> psi;                 ///< out: psi_k as (x, y) pairs (2 per agent), m
  /// optional: the global id of each agent, keying its noise (empty: the index is the id). A
  /// backend holding a subset of the fleet (an MPI domain) passes it so the noise never depends
  /// on where an agent sits in memory.
  std::span<const std::uint64_t> id = {};
};

/// (4.5)-(4.7) and the adapt line of (4.4) for agents [begin, end):
/// u = u° + n^u, d = u°(w° - x_k) + n^d, d^ = d + u x_k, psi_k = w_k + mu u^T (d^ - u w_k).
void adapt_range(const SensingParams& p, const AdaptView& v, std::size_t begin, std::size_t end);
/// adapt_range as a branch-free lane loop (vectorised on AVX-512), copy `isa` (kAuto: the widest
/// the CPU has); the same bits as adapt_range, the plain reference.
void adapt_lanes_range_isa(SimdIsa isa, const SensingParams& p, const AdaptView& v, std::size_t begin, std::size_t end);
/// Runs adapt_lanes_range_isa over all agents on the OpenMP team.
void adapt(const SensingParams& p, const AdaptView& v);

/// Columns of a combine pass: w_k = sum over l in N_k of a_lk psi_l (self first, then N_k's order).
struct CombineView {
  std::span<const std::int32_t> neighbors;  ///< n_max ids per agent, by (distance, id), -1 = none
  std::span<const std::uint8_t> count;      ///< valid ids per row
  std::size_t n_max = 6;
  std::span<const std::uint8_t> active;  ///< nonzero = agent takes part (others keep w)
  std::span<const double> psi;           ///< intermediate values of every agent, (x, y) pairs
  std::span<double> wx, wy;              ///< out: combined estimates
  /// optional, the predator estimate's (4.33): when set, prev gets every agent's w before the
  /// combine and rate = (w - prev) * inv_dt after it (an inactive agent keeps w: rate 0)
  std::span<double> prev_x = {}, prev_y = {}, rate_x = {}, rate_y = {};
  double inv_dt = 1.0;  ///< 1 / dt, 1/s
};

/// The combine line of (4.4) (or of (4.23)) for agents [begin, end), and (4.33) when v asks.
void combine_range(Weights weights, const CombineView& v, std::size_t begin, std::size_t end);
/// Runs combine_range over all agents on the OpenMP team.
void combine(Weights weights, const CombineView& v);

/// Columns of the group-velocity adapt pass (4.23): psi_k = (1 - mu_v) v^g_k + mu_v v_k.
struct GroupAdaptView {
  std::span<const double> vg_x, vg_y;  ///< group velocity estimates v^g_{k,i-1}, m/s
  std::span<const double> v_x, v_y;    ///< own velocities v_{k,i}, m/s
  std::span<double> psi;               ///< out: (x, y) pairs, m/s
};

/// The adapt line of (4.23) for agents [begin, end).
void group_adapt_range(double mu_v, const GroupAdaptView& v, std::size_t begin, std::size_t end);
/// Runs group_adapt_range over all agents on the OpenMP team.
void group_adapt(double mu_v, const GroupAdaptView& v);

/// Weight a_lk of neighbour l (|N_l| = count_l + 1) in agent k's combination (|N_k| = count_k + 1).
inline double combination_weight(Weights w, std::size_t count_k, std::size_t count_l) {
  if (w == Weights::kUniform) return 1.0 / static_cast<double>(count_k + 1);
  const std::size_t m = count_k > count_l ? count_k : count_l;
  return 1.0 / static_cast<double>(m + 1);
}

}  // namespace shoal::kernels
