#include "kernels/diffusion.hpp"

#include <cmath>
#include <cstring>
#include <numbers>

#include "kernels/isa.hpp"
#include "kernels/parallel.hpp"

namespace shoal::kernels {

void adapt_range(const SensingParams& p, const AdaptView& v, std::size_t begin, std::size_t end) {
  for (std::size_t k = begin; k < end; ++k) {
    if (!v.active[k]) {
      v.psi[2 * k] = v.wx[k];
      v.psi[2 * k + 1] = v.wy[k];
      continue;
    }
    const double ex = p.target_x - v.x[k], ey = p.target_y - v.y[k];
    const double dist = std::sqrt(ex * ex + ey * ey);
    // (4.6): u° is the unit direction to the target; at the target itself any direction serves.
    const double ux0 = dist > 0 ? ex / dist : 1.0, uy0 = dist > 0 ? ey / dist : 0.0;
    double nu0 = 0, nu1 = 0, nd = 0, unused = 0;
    // One random_prefix for both streams (the same bits as normal_pair's full chain).
    const std::uint64_t prefix = random_prefix(p.seed, v.id.empty() ? k : v.id[k], p.step);
    if (p.noise_u > 0) normal_pair_from(prefix, p.direction_stream, nu0, nu1);
    if (p.noise_d > 0) normal_pair_from(prefix, p.distance_stream, nd, unused);
    // (4.7): noisy direction and distance, and the regression d^ = d + u x_k.
    const double ux = ux0 + p.noise_u * nu0, uy = uy0 + p.noise_u * nu1;
    const double d = (ux0 * ex + uy0 * ey) + p.noise_d * nd;
    const double dhat = d + (ux * v.x[k] + uy * v.y[k]);
    // (4.4) adapt: psi = w + mu u^T (d^ - u w).
    const double innovation = dhat - (ux * v.wx[k] + uy * v.wy[k]);
    v.psi[2 * k] = v.wx[k] + p.mu * ux * innovation;
    v.psi[2 * k + 1] = v.wy[k] + p.mu * uy * innovation;
  }
}

namespace {

// adapt_range as a branch-free lane loop, operation for operation: every agent computes its noise
// and its psi, and selects replace the branches (inactive agents keep w; the noise of a zero
// noise level is 0), so the loop vectorises where the ISA has the 64-bit integer and conversion
// operations (AVX-512F: the mix64 chain, the uniforms from 32-bit halves, log_poly and
// sincos_reduced with selects). The same bits as adapt_range (tests/test_kernels_diffusion.cpp).
template <bool kIds>
[[gnu::always_inline]] inline void adapt_lanes(const SensingParams& p, const AdaptView& v, std::size_t begin,
                                               std::size_t end) {
  const double* __restrict x = v.x.data();
  const double* __restrict y = v.y.data();
  const double* __restrict wx = v.wx.data();
  const double* __restrict wy = v.wy.data();
  const std::uint8_t* __restrict active = v.active.data();
  const std::uint64_t* __restrict ids = v.id.data();
  double* __restrict psi = v.psi.data();
  // The parameters in locals (p could alias the outputs as far as the compiler knows).
  const bool noise_u = p.noise_u > 0, noise_d = p.noise_d > 0;
  const std::uint64_t seed = p.seed, step = p.step;
  const Stream direction = p.direction_stream, distance = p.distance_stream;
  const double tx = p.target_x, ty = p.target_y, sigma_u = p.noise_u, sigma_d = p.noise_d, mu = p.mu;
  const double two_pi = 2.0 * std::numbers::pi;
#pragma omp simd
  for (std::size_t k = begin; k < end; ++k) {
    const double ex = tx - x[k], ey = ty - y[k];
    const double dist = std::sqrt(ex * ex + ey * ey);
    // Every operation is done unconditionally and the results selected (a conditional division or
    // product may trap, so the compiler would keep the branch): the same values as adapt_range.
    const double qx = ex / dist, qy = ey / dist;
    const double ux0 = dist > 0 ? qx : 1.0, uy0 = dist > 0 ? qy : 0.0;
    const std::uint64_t prefix = random_prefix(seed, kIds ? ids[k] : k, step);
    // normal_pair_from of both streams, written out (one pair is used whole, one half).
    const double a0 = uniform01(random_bits_from(prefix, direction, 0));
    const double b0 = uniform01(random_bits_from(prefix, direction, 1));
    const double a1 = uniform01(random_bits_from(prefix, distance, 0));
    const double b1 = uniform01(random_bits_from(prefix, distance, 1));
    const double r0 = std::sqrt(-2.0 * log_poly(a0)), r1 = std::sqrt(-2.0 * log_poly(a1));
    double s0, c0, s1, c1;
    sincos_reduced(two_pi * b0, s0, c0);  // |2 pi b| < 2 pi: sincos_poly's polynomial path
    sincos_reduced(two_pi * b1, s1, c1);
    const double n0 = r0 * c0, n1 = r0 * s0, n2 = r1 * c1;
    const double nu0 = noise_u ? n0 : 0.0, nu1 = noise_u ? n1 : 0.0;
    const double nd = noise_d ? n2 : 0.0;
    const double ux = ux0 + sigma_u * nu0, uy = uy0 + sigma_u * nu1;
    const double d = (ux0 * ex + uy0 * ey) + sigma_d * nd;
    const double dhat = d + (ux * x[k] + uy * y[k]);
    const double innovation = dhat - (ux * wx[k] + uy * wy[k]);
    const double px = wx[k] + mu * ux * innovation;
    const double py = wy[k] + mu * uy * innovation;
    psi[2 * k] = px;
    psi[2 * k + 1] = py;
  }
  // Inactive agents keep w (a second pass: a byte mask in the lane loop keeps it from vectorising).
  for (std::size_t k = begin; k < end; ++k) {
    if (!active[k]) {
      psi[2 * k] = wx[k];
      psi[2 * k + 1] = wy[k];
    }
  }
}

// adapt_lanes for views with and without global ids.
[[gnu::always_inline]] inline void adapt_lanes_either(const SensingParams& p, const AdaptView& v, std::size_t b,
                                                      std::size_t e) {
  if (v.id.empty()) {
    adapt_lanes<false>(p, v, b, e);
  } else {
    adapt_lanes<true>(p, v, b, e);
  }
}

// One copy per instruction set (the same source, so the same bits); AVX-512 vectorises it.
void adapt_lanes_any(const SensingParams& p, const AdaptView& v, std::size_t b, std::size_t e) {
  adapt_lanes_either(p, v, b, e);
}
SHOAL_TARGET_AVX512_DQ void adapt_lanes_avx512(const SensingParams& p, const AdaptView& v, std::size_t b,
                                               std::size_t e) {
  adapt_lanes_either(p, v, b, e);
}

}  // namespace

void adapt_lanes_range_isa(SimdIsa isa, const SensingParams& p, const AdaptView& v, std::size_t begin,
                           std::size_t end) {
  if (resolve_simd_isa(isa) == SimdIsa::kAvx512) {
    adapt_lanes_avx512(p, v, begin, end);
  } else {
    adapt_lanes_any(p, v, begin, end);
  }
}

void adapt(const SensingParams& p, const AdaptView& v) {
  for_blocks(v.x.size(),
             [&](std::size_t, std::size_t b, std::size_t e) { adapt_lanes_range_isa(SimdIsa::kAuto, p, v, b, e); });
}

namespace {

// Two doubles as one vector (GCC's vector extension: SSE2 on x86-64), for an (x, y) sum.
using Pair = double __attribute__((vector_size(16)));

// Agent l's (x, y) pair of psi, one 16-byte load.
inline Pair pair_at(const double* psi, std::size_t l) {
  Pair v;
  std::memcpy(&v, psi + 2 * l, sizeof v);
  return v;
}

// The weights are a template argument: with uniform ones a row's weight 1 / (|N_k|) is one
// division before the walk (the same value combination_weight gives every neighbour), and no
// neighbour's count is read.
template <Weights kWeights, bool kRate>
void combine_rows(const CombineView& v, std::size_t begin, std::size_t end) {
  const std::size_t stride = v.n_max;
  const std::int32_t* __restrict rows = v.neighbors.data();
  const std::uint8_t* __restrict count = v.count.data();
  const std::uint8_t* __restrict active = v.active.data();
  const double* __restrict psi = v.psi.data();
  double* __restrict wx = v.wx.data();
  double* __restrict wy = v.wy.data();
  for (std::size_t k = begin; k < end; ++k) {
    const Pair prev = {wx[k], wy[k]};
    if constexpr (kRate) v.prev_x[k] = prev[0], v.prev_y[k] = prev[1];
    if (active[k]) {
      const std::size_t ck = count[k];
      const std::int32_t* row = rows + k * stride;
      // Sum in a fixed order, self last with the remaining weight so that (4.3) holds exactly. The
      // x and y sums are the two lanes of one vector: per lane the same IEEE operations as two
      // scalar sums, in half the instructions and one chain of additions instead of two.
      Pair s = {0.0, 0.0};
      double a_kk;
      if constexpr (kWeights == Weights::kUniform) {
        // Every weight, the agent's own too, is 1 / (|N_k|) (combination_weight's uniform rule).
        const double a = combination_weight(kWeights, ck, 0);
        for (std::size_t j = 0; j < ck; ++j) {
          const auto l = static_cast<std::size_t>(row[j]);
          s += a * pair_at(psi, l);
        }
        a_kk = a;
      } else {
        double wsum = 0;
        for (std::size_t j = 0; j < ck; ++j) {
          const auto l = static_cast<std::size_t>(row[j]);
          const double a = combination_weight(kWeights, ck, count[l]);
          s += a * pair_at(psi, l);
          wsum += a;
        }
        a_kk = 1.0 - wsum;
      }
      const Pair w = s + a_kk * pair_at(psi, k);
      wx[k] = w[0];
      wy[k] = w[1];
    }
    if constexpr (kRate) {
      // (w - prev) / dt as the step wrote it before: the stored w less the stored prev, times 1/dt.
      const Pair rate = (Pair{wx[k], wy[k]} - prev) * v.inv_dt;
      v.rate_x[k] = rate[0], v.rate_y[k] = rate[1];
    }
  }
}

template <Weights kWeights>
void combine_rows_either(const CombineView& v, std::size_t begin, std::size_t end) {
  // The rate's copy and difference ride on the combine's walk over the agents: no pass of their own.
  if (v.rate_x.empty()) {
    combine_rows<kWeights, false>(v, begin, end);
  } else {
    combine_rows<kWeights, true>(v, begin, end);
  }
}

}  // namespace

void combine_range(Weights weights, const CombineView& v, std::size_t begin, std::size_t end) {
  if (weights == Weights::kUniform) {
    combine_rows_either<Weights::kUniform>(v, begin, end);
  } else {
    combine_rows_either<Weights::kMetropolis>(v, begin, end);
  }
}

void combine(Weights weights, const CombineView& v) {
  for_blocks(v.wx.size(), [&](std::size_t, std::size_t b, std::size_t e) { combine_range(weights, v, b, e); });
}

void group_adapt_range(double mu_v, const GroupAdaptView& v, std::size_t begin, std::size_t end) {
  const double* __restrict gx = v.vg_x.data();
  const double* __restrict gy = v.vg_y.data();
  const double* __restrict vx = v.v_x.data();
  const double* __restrict vy = v.v_y.data();
  double* __restrict psi = v.psi.data();
#pragma omp simd
  for (std::size_t k = begin; k < end; ++k) {
    psi[2 * k] = (1.0 - mu_v) * gx[k] + mu_v * vx[k];
    psi[2 * k + 1] = (1.0 - mu_v) * gy[k] + mu_v * vy[k];
  }
}

void group_adapt(double mu_v, const GroupAdaptView& v) {
  for_blocks(v.vg_x.size(), [&](std::size_t, std::size_t b, std::size_t e) { group_adapt_range(mu_v, v, b, e); });
}

}  // namespace shoal::kernels
