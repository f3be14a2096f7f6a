#include "kernels/diffusion.hpp"

#include <cmath>

#include "kernels/parallel.hpp"

namespace shoal::kernels {

void adapt_range(const SensingParams& p, const AdaptView& v, std::size_t begin, std::size_t end) {
  for (std::size_t k = begin; k < end; ++k) {
    if (!v.active[k]) {
      v.psi_x[k] = v.wx[k];
      v.psi_y[k] = v.wy[k];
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
    v.psi_x[k] = v.wx[k] + p.mu * ux * innovation;
    v.psi_y[k] = v.wy[k] + p.mu * uy * innovation;
  }
}

void adapt(const SensingParams& p, const AdaptView& v) {
  for_blocks(v.x.size(), [&](std::size_t, std::size_t b, std::size_t e) { adapt_range(p, v, b, e); });
}

void combine_range(Weights weights, const CombineView& v, std::size_t begin, std::size_t end) {
  const std::size_t stride = v.n_max;
  for (std::size_t k = begin; k < end; ++k) {
    if (!v.active[k]) continue;
    const std::size_t ck = v.count[k];
    const std::int32_t* row = v.neighbors.data() + k * stride;
    // Sum in a fixed order, self last with the remaining weight so that (4.3) holds exactly.
    double sx = 0, sy = 0, wsum = 0;
    for (std::size_t j = 0; j < ck; ++j) {
      const auto l = static_cast<std::size_t>(row[j]);
      const double a = combination_weight(weights, ck, v.count[l]);
      sx += a * v.psi_x[l];
      sy += a * v.psi_y[l];
      wsum += a;
    }
    const double a_kk = weights == Weights::kUniform ? 1.0 / static_cast<double>(ck + 1) : 1.0 - wsum;
    v.wx[k] = sx + a_kk * v.psi_x[k];
    v.wy[k] = sy + a_kk * v.psi_y[k];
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
  double* __restrict px = v.psi_x.data();
  double* __restrict py = v.psi_y.data();
#pragma omp simd
  for (std::size_t k = begin; k < end; ++k) {
    px[k] = (1.0 - mu_v) * gx[k] + mu_v * vx[k];
    py[k] = (1.0 - mu_v) * gy[k] + mu_v * vy[k];
  }
}

void group_adapt(double mu_v, const GroupAdaptView& v) {
  for_blocks(v.vg_x.size(), [&](std::size_t, std::size_t b, std::size_t e) { group_adapt_range(mu_v, v, b, e); });
}

}  // namespace shoal::kernels
