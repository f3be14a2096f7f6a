#include "kernels/navigation.hpp"

#include <cmath>
#include <limits>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "kernels/agent_math.hpp"
#include "kernels/isa.hpp"
#include "kernels/navigation_agent.hpp"
#include "kernels/parallel.hpp"
#include "kernels/sincos.hpp"
#include "kernels/types.hpp"

namespace shoal::kernels {
namespace {

// The scene's parameters in the common struct of kernels/navigation_agent.hpp.
NavConstants constants(const NavigationParams& p) {
  return {p.dt,     p.r_p,  p.spacing, p.reunion_range, p.range,         p.alpha,          p.beta,
          p.lambda, p.gamma, p.v_max,  p.food_softening, p.v_e,          p.theta_c,        p.predator_theta,
          p.exit_margin, p.predator ? 1 : 0, p.replan ? 1 : 0, p.side_from_truth ? 1 : 0};
}

constexpr unsigned kAllSides = 1u | 2u | 4u;  // front, left, right (nav_sides)

}  // namespace

void potential_field(const NavigationView& v, std::size_t k, double spacing, double& dx, double& dy) {
  const std::size_t c = v.count[k];
  const std::int32_t* row = v.neighbors.data() + k * v.n_max;
  double sx = 0, sy = 0;
  std::size_t used = 0;
  for (std::size_t j = 0; j < c; ++j) {
    const auto l = static_cast<std::size_t>(row[j]);
    double px, py;
    if (!nav_potential_pair(v.x[l] - v.x[k], v.y[l] - v.y[k], spacing, px, py)) continue;
    sx += px;
    sy += py;
    ++used;
  }
  // The thesis divides by |N_k| - 1, the number of others in N_k (here: those with a direction).
  dx = used ? sx / static_cast<double>(used) : 0.0;
  dy = used ? sy / static_cast<double>(used) : 0.0;
}

constexpr std::size_t kLaneRow = 8;  // the longest row the lane copies take

#if defined(__x86_64__)
// potential_field with the pulls of one row (n_max <= 8) in AVX-512 lanes: the row's positions
// gathered, then the same IEEE operations per pair as nav_potential_pair (sqrt, divide, multiply;
// intrinsics are never contracted), a pair kept where d < 1e-12 fails (so NaN is kept, as there).
// The kept pulls are summed in row order, as potential_field does; a lane not kept adds +0.0,
// which leaves a sum that started at +0.0 unchanged (it is never -0.0), so the bits are the same.
namespace {
SHOAL_TARGET_AVX512_POPCNT inline void potential_field_avx512(const NavigationView& v, std::size_t k, double spacing,
                                                             double& dx, double& dy) {
  const std::size_t c = v.count[k];
  const auto valid = static_cast<__mmask8>((1u << c) - 1u);
  const std::int32_t* row = v.neighbors.data() + k * v.n_max;
  const __m256i ids = _mm256_maskz_loadu_epi32(valid, row);
  const __m512d zero = _mm512_setzero_pd();
  const __m512d xl = _mm512_mask_i32gather_pd(zero, valid, ids, v.x.data(), 8);
  const __m512d yl = _mm512_mask_i32gather_pd(zero, valid, ids, v.y.data(), 8);
  const __m512d ex = _mm512_sub_pd(xl, _mm512_set1_pd(v.x[k]));
  const __m512d ey = _mm512_sub_pd(yl, _mm512_set1_pd(v.y[k]));
  const __m512d d = _mm512_maskz_sqrt_pd(valid, _mm512_add_pd(_mm512_mul_pd(ex, ex), _mm512_mul_pd(ey, ey)));
  const __mmask8 kept = _mm512_mask_cmp_pd_mask(valid, d, _mm512_set1_pd(1e-12), _CMP_NLT_UQ);
  const __m512d f = _mm512_sub_pd(_mm512_set1_pd(1.0), _mm512_div_pd(_mm512_set1_pd(spacing), d));
  alignas(64) double px[kLaneRow], py[kLaneRow];
  _mm512_store_pd(px, _mm512_maskz_mul_pd(kept, f, ex));
  _mm512_store_pd(py, _mm512_maskz_mul_pd(kept, f, ey));
  double sx = 0, sy = 0;
  for (std::size_t j = 0; j < c; ++j) {
    sx += px[j];
    sy += py[j];
  }
  const auto used = static_cast<std::size_t>(__builtin_popcount(kept));
  dx = used ? sx / static_cast<double>(used) : 0.0;
  dy = used ? sy / static_cast<double>(used) : 0.0;
}

SHOAL_TARGET_AVX512_POPCNT void potential_field_avx512_call(const NavigationView& v, std::size_t k, double spacing,
                                                            double& dx, double& dy) {
  potential_field_avx512(v, k, spacing, dx, dy);
}
}  // namespace

bool potential_field_lanes(const NavigationView& v, std::size_t k, double spacing, double& dx, double& dy) {
  if (!simd_isa_supported(SimdIsa::kAvx512) || v.n_max > kLaneRow) return false;
  potential_field_avx512_call(v, k, spacing, dx, dy);
  return true;
}
#else
bool potential_field_lanes(const NavigationView&, std::size_t, double, double&, double&) { return false; }
#endif

namespace {

// The sides (nav_sides bits) of agent k's row members within `sense` (m): a subset of what the
// range-`sense` visit of reunion finds, since the rows are agents of this grid within R (MODEL.md
// s3). Same dx, dy, d2 expressions as for_each_within (positions are those the grid copied), so
// the test is the visit's own.
unsigned row_sides(const NavigationView& v, std::size_t k, double fx, double fy, double sense) {
  const double sense2 = sense * sense;
  unsigned covered = 0;
  const std::size_t c = v.count[k];
  const std::int32_t* row = v.neighbors.data() + k * v.n_max;
  const double xk = v.x[k], yk = v.y[k];
  for (std::size_t j = 0; j < c; ++j) {
    const auto l = static_cast<std::size_t>(row[j]);
    const double dx = v.x[l] - xk, dy = v.y[l] - yk;
    const double d2 = dx * dx + dy * dy;
    if (l != k && d2 > 0 && d2 <= sense2) covered |= static_cast<unsigned>(nav_sides(fx, fy, dx, dy));
  }
  return covered;
}

#if defined(__x86_64__)
// row_sides for a row of up to kLaneRow in AVX-512 lanes: the same compares on the same
// products, OR-ed (any order gives the same bits).
SHOAL_TARGET_AVX512_POPCNT inline unsigned row_sides_avx512(const NavigationView& v, std::size_t k, double fx,
                                                           double fy, double sense) {
  const std::size_t c = v.count[k];
  const auto valid = static_cast<__mmask8>((1u << c) - 1u);
  const std::int32_t* row = v.neighbors.data() + k * v.n_max;
  const __m256i ids = _mm256_maskz_loadu_epi32(valid, row);
  const __m512d zero = _mm512_setzero_pd();
  const __m512d dx = _mm512_sub_pd(_mm512_mask_i32gather_pd(zero, valid, ids, v.x.data(), 8), _mm512_set1_pd(v.x[k]));
  const __m512d dy = _mm512_sub_pd(_mm512_mask_i32gather_pd(zero, valid, ids, v.y.data(), 8), _mm512_set1_pd(v.y[k]));
  const __m512d d2 = _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy));
  __mmask8 m = _mm256_mask_cmpneq_epi32_mask(valid, ids, _mm256_set1_epi32(static_cast<std::int32_t>(k)));
  m = _mm512_mask_cmp_pd_mask(m, d2, zero, _CMP_GT_OQ);
  m = _mm512_mask_cmp_pd_mask(m, d2, _mm512_set1_pd(sense * sense), _CMP_LE_OQ);
  const __m512d vfx = _mm512_set1_pd(fx), vfy = _mm512_set1_pd(fy), nfy = _mm512_set1_pd(-fy);
  const __m512d l0 = _mm512_add_pd(_mm512_mul_pd(vfx, dx), _mm512_mul_pd(vfy, dy));
  const __m512d l1 = _mm512_add_pd(_mm512_mul_pd(nfy, dx), _mm512_mul_pd(vfx, dy));
  const bool front = _mm512_mask_cmp_pd_mask(m, l0, zero, _CMP_GT_OQ) != 0;
  const bool left = _mm512_mask_cmp_pd_mask(m, l1, zero, _CMP_GT_OQ) != 0;
  const bool right = _mm512_mask_cmp_pd_mask(m, l1, zero, _CMP_LT_OQ) != 0;
  return (front ? 1u : 0u) | (left ? 2u : 0u) | (right ? 4u : 0u);
}
#else
// Off x86-64 no lane copy is instantiated (navigation_range_isa runs the plain one); these names
// only let navigation_agents compile.
inline void potential_field_avx512(const NavigationView& v, std::size_t k, double spacing, double& dx, double& dy) {
  potential_field(v, k, spacing, dx, dy);
}
inline unsigned row_sides_avx512(const NavigationView& v, std::size_t k, double fx, double fy, double sense) {
  return row_sides(v, k, fx, fy, sense);
}
#endif

// reunion after the row: the visit (unless the row covers every side) and the edges' pulls.
void reunion_from(const NavigationView& v, std::size_t k, double fx, double fy, double range, double sense,
                  unsigned covered, double& bx, double& by) {
  bx = by = 0.0;
  const auto self = static_cast<std::int32_t>(k);
  // When the row already covers all three sides, k has no edge and the visit (3 x 3 cells, about
  // 20 candidates) cannot change that.
  if (covered != kAllSides) {
    for_each_within(v.grid, v.x[k], v.y[k], sense, [&](std::int32_t id, double dx, double dy, double d2) {
      if (id != self && d2 > 0) covered |= static_cast<unsigned>(nav_sides(fx, fy, dx, dy));
    });
  }
  const unsigned edges = ~covered & kAllSides;
  if (edges == 0) return;
  // (4.14): on each edge, the nearest agent on that side (so not in N_k, and beyond R), by (d^2, id).
  constexpr double kInf = std::numeric_limits<double>::infinity();
  double best_d2[3] = {kInf, kInf, kInf};
  std::int32_t best_id[3] = {-1, -1, -1};
  double best_dx[3] = {0, 0, 0}, best_dy[3] = {0, 0, 0};
  for_each_within(v.grid, v.x[k], v.y[k], range, [&](std::int32_t id, double dx, double dy, double d2) {
    if (id == self || d2 <= 0) return;
    const unsigned s = static_cast<unsigned>(nav_sides(fx, fy, dx, dy)) & edges;
    for (int b = 0; b < 3; ++b) {
      if (!(s & (1u << b))) continue;
      if (d2 < best_d2[b] || (d2 == best_d2[b] && id < best_id[b])) {
        best_d2[b] = d2;
        best_id[b] = id;
        best_dx[b] = dx;
        best_dy[b] = dy;
      }
    }
  });
  // (4.15): v^b is the mean of the unit vectors found.
  int found = 0;
  for (int b = 0; b < 3; ++b) {
    if (best_id[b] < 0) continue;
    const double d = std::sqrt(best_d2[b]);
    bx += best_dx[b] / d;
    by += best_dy[b] / d;
    ++found;
  }
  if (found) {
    bx /= found;
    by /= found;
  }
}
}  // namespace

void reunion(const NavigationView& v, std::size_t k, double fx, double fy, double range, double sense, double& bx,
             double& by) {
  // Edges (Table 4.2) [choice, ours]: k is on its front / left / right edge when no agent within
  // the communication range R lies on that side. Counting only the n_max agents of N_k would
  // make agents in a dense group (more than n_max within R) "edges" towards group mates they
  // merely do not combine with, and the reunion pull (weight lambda beta = 1 m/s) would then
  // compress the group instead of reuniting fragments.
  bx = by = 0.0;
  if (range <= 0) return;
  reunion_from(v, k, fx, fy, range, sense, row_sides(v, k, fx, fy, sense), bx, by);
}

namespace {

// The agents [begin, end); Lanes: the potential field and the reunion's row in AVX-512 lanes
// (potential_field_lanes, row_sides_avx512).
template <bool Lanes>
[[gnu::always_inline]] inline void navigation_agents(const NavigationParams& p, const NavigationView& v,
                                                     std::size_t begin, std::size_t end) {
  const NavConstants c = constants(p);
  // The positions of the neighbours of the agent kAhead on are requested now: in a fleet whose ids
  // have mixed they lie anywhere in memory (BM_StepShuffled at 10^6: 378 -> 342 ms a step, one
  // thread), and in an ordered one the requests are cheap hits.
  constexpr std::size_t kAhead = 16;
  for (std::size_t k = begin; k < end; ++k) {
    if (k + kAhead < end) {
      const std::int32_t* ahead = v.neighbors.data() + (k + kAhead) * v.n_max;
      for (std::size_t j = 0; j < v.count[k + kAhead]; ++j) {
        __builtin_prefetch(v.x.data() + ahead[j]);
        __builtin_prefetch(v.y.data() + ahead[j]);
      }
    }
    if (v.mode[k] == static_cast<std::uint8_t>(Mode::kCaptured)) {
      v.v_x[k] = v.v_y[k] = v.delta_x[k] = v.delta_y[k] = 0.0;
      continue;
    }
    // The fields the rules read; the write-only ones are stored below where a.wrote says.
    NavAgent a{.x = v.x[k], .y = v.y[k], .theta = v.theta[k], .wf_x = v.wf_x[k], .wf_y = v.wf_y[k],
               .wp_x = v.wp_x[k], .wp_y = v.wp_y[k], .vp_x = v.vp_x[k], .vp_y = v.vp_y[k], .vg_x = v.vg_x[k],
               .vg_y = v.vg_y[k], .dx = 0, .dy = 0, .mode = v.mode[k], .v_x = v.v_x[k], .v_y = v.v_y[k],
               .thetad = v.thetad[k], .xd = 0, .yd = 0, .vd = 0, .wd = 0, .evade_x0 = 0, .evade_y0 = 0, .wrote = 0,
               .forage = 0, .ax = 0, .ay = 0, .fx = 0, .fy = 0};
    double dx = 0, dy = 0;  // locals: a reference into `a` would keep it in memory
    if constexpr (Lanes) {
      potential_field_avx512(v, k, p.spacing, dx, dy);
    } else {
      potential_field(v, k, p.spacing, dx, dy);
    }
    v.delta_x[k] = a.dx = dx;
    v.delta_y[k] = a.dy = dy;
    // Areas and evasion (kernels/navigation_agent.hpp), the reunion term over the cell list, then
    // the combination and the reference.
    nav_begin(c, a);
    if (a.forage != 0) {
      double bx = 0, by = 0;
      // An edge has no agent within R on its side, so a search no wider than R finds none there:
      // the term is (0, 0) unless the reunion looks beyond R (the thesis scenes' [choice] is R).
      if (p.reunion_range > p.range) {
        const unsigned covered =
            Lanes ? row_sides_avx512(v, k, a.fx, a.fy, p.range) : row_sides(v, k, a.fx, a.fy, p.range);
        reunion_from(v, k, a.fx, a.fy, p.reunion_range, p.range, covered, bx, by);
      }
      nav_end(c, bx, by, a);
    }
    v.mode[k] = static_cast<std::uint8_t>(a.mode);
    v.v_x[k] = a.v_x, v.v_y[k] = a.v_y;
    v.thetad[k] = a.thetad;
    if (a.wrote & kWroteReference) v.xd[k] = a.xd, v.yd[k] = a.yd;
    if (a.wrote & kWroteDrive) v.vd[k] = a.vd, v.wd[k] = a.wd;
    if (a.wrote & kWroteAnchor) v.evade_x0[k] = a.evade_x0, v.evade_y0[k] = a.evade_y0;
  }
}

#if defined(__x86_64__)
// Flattened: the lane functions are inlined here, where the target matches (an always_inline
// chain through the generic navigation_agents would not type-check its target).
[[gnu::flatten]] SHOAL_TARGET_AVX512_POPCNT void navigation_range_avx512(const NavigationParams& p,
                                                                         const NavigationView& v, std::size_t begin,
                                                                         std::size_t end) {
  navigation_agents<true>(p, v, begin, end);
}
#endif

}  // namespace

void navigation_range(const NavigationParams& p, const NavigationView& v, std::size_t begin, std::size_t end) {
  navigation_agents<false>(p, v, begin, end);
}

void navigation_range_isa(SimdIsa isa, const NavigationParams& p, const NavigationView& v, std::size_t begin,
                          std::size_t end) {
#if defined(__x86_64__)
  if (resolve_simd_isa(isa) == SimdIsa::kAvx512 && v.n_max <= kLaneRow) {
    navigation_range_avx512(p, v, begin, end);
    return;
  }
#endif
  navigation_range(p, v, begin, end);
}

void navigation(const NavigationParams& p, const NavigationView& v) {
  for_blocks(v.x.size(),
             [&](std::size_t, std::size_t b, std::size_t e) { navigation_range_isa(SimdIsa::kAuto, p, v, b, e); });
}

}  // namespace shoal::kernels
