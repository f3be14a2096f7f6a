#include "kernels/navigation.hpp"

#include <cmath>
#include <limits>
#include <numbers>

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
  return {p.dt,
          p.r_p,
          p.spacing,
          p.reunion_range,
          p.range,
          p.alpha,
          p.beta,
          p.lambda,
          p.gamma,
          p.v_max,
          p.food_softening,
          p.v_e,
          p.theta_c,
          p.predator_theta,
          p.exit_margin,
          p.predator ? 1 : 0,
          p.replan ? 1 : 0,
          p.side_from_truth ? 1 : 0};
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
// range-`sense` visit of reunion finds, since the rows are agents of this grid within R (docs/model.md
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

// The positions of the neighbours of agent k are requested now (navigation_agents asks for the
// agent kAhead on): in a fleet whose ids have mixed they lie anywhere in memory (BM_StepShuffled at
// 10^6: 378 -> 342 ms a step, one thread), and in an ordered one the requests are cheap hits.
constexpr std::size_t kAhead = 16;

inline void prefetch_row(const NavigationView& v, std::size_t k) {
  const std::int32_t* row = v.neighbors.data() + k * v.n_max;
  for (std::size_t j = 0; j < v.count[k]; ++j) {
    __builtin_prefetch(v.x.data() + row[j]);
    __builtin_prefetch(v.y.data() + row[j]);
  }
}

// Agent k; Lanes: the potential field and the reunion's row in AVX-512 lanes (potential_field_lanes,
// row_sides_avx512).
template <bool Lanes>
[[gnu::always_inline]] inline void navigation_agent(const NavConstants& c, const NavigationParams& p,
                                                    const NavigationView& v, std::size_t k) {
  if (v.mode[k] == static_cast<std::uint8_t>(Mode::kCaptured)) {
    v.v_x[k] = v.v_y[k] = v.delta_x[k] = v.delta_y[k] = 0.0;
    return;
  }
  // The fields the rules read; the write-only ones are stored below where a.wrote says.
  NavAgent a{.x = v.x[k],
             .y = v.y[k],
             .theta = v.theta[k],
             .wf_x = v.wf_x[k],
             .wf_y = v.wf_y[k],
             .wp_x = v.wp_x[k],
             .wp_y = v.wp_y[k],
             .vp_x = v.vp_x[k],
             .vp_y = v.vp_y[k],
             .vg_x = v.vg_x[k],
             .vg_y = v.vg_y[k],
             .dx = 0,
             .dy = 0,
             .mode = v.mode[k],
             .v_x = v.v_x[k],
             .v_y = v.v_y[k],
             .thetad = v.thetad[k],
             .xd = 0,
             .yd = 0,
             .vd = 0,
             .wd = 0,
             .evade_x0 = 0,
             .evade_y0 = 0,
             .wrote = 0,
             .forage = 0,
             .ax = 0,
             .ay = 0,
             .fx = 0,
             .fy = 0};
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

// The agents [begin, end), one at a time.
template <bool Lanes>
[[gnu::always_inline]] inline void navigation_agents(const NavigationParams& p, const NavigationView& v,
                                                     std::size_t begin, std::size_t end) {
  const NavConstants c = constants(p);
  for (std::size_t k = begin; k < end; ++k) {
    if (k + kAhead < end) prefetch_row(v, k + kAhead);
    navigation_agent<Lanes>(c, p, v, k);
  }
}

#if defined(__x86_64__)
// Lanes of eight agents, AVX-512 (the forage lanes below). Negation flips the sign bit, as the
// unary minus does.
SHOAL_TARGET_AVX512 inline __m512d neg_lanes(__m512d a) {
  return _mm512_castsi512_pd(
      _mm512_xor_si512(_mm512_castpd_si512(a), _mm512_set1_epi64(static_cast<long long>(0x8000000000000000ull))));
}

// atan2_poly(y, x) in lanes where its arguments take the general path: both finite and nonzero,
// x != 1 and |y / x| in [2^-29, 2^66), so that atan_poly reduces |y / x| on one of its five
// intervals. The same IEEE operations in the same order (each interval's quotient is formed from
// the blended numerator and denominator; the unreduced one is |y / x| / 1). `general` gets the
// lanes of m that took this path; the others are the caller's to compute in scalar. The constants
// are agent_math.hpp's, by name (kAtan*).
SHOAL_TARGET_AVX512 inline __m512d atan2_lanes(__m512d y, __m512d x, __mmask8 m, __mmask8& general) {
  const __m512d zero = _mm512_setzero_pd(), one = _mm512_set1_pd(1.0);
  const __m512d inf = _mm512_set1_pd(std::numeric_limits<double>::infinity());
  const __m512d q = _mm512_abs_pd(_mm512_div_pd(y, x));
  __mmask8 g = _mm512_mask_cmp_pd_mask(m, _mm512_abs_pd(x), inf, _CMP_LT_OQ);
  g = _mm512_mask_cmp_pd_mask(g, _mm512_abs_pd(y), inf, _CMP_LT_OQ);
  g = _mm512_mask_cmp_pd_mask(g, x, zero, _CMP_NEQ_OQ);
  g = _mm512_mask_cmp_pd_mask(g, y, zero, _CMP_NEQ_OQ);
  g = _mm512_mask_cmp_pd_mask(g, x, one, _CMP_NEQ_OQ);
  g = _mm512_mask_cmp_pd_mask(g, q, _mm512_set1_pd(kAtanTiny), _CMP_GE_OQ);
  g = _mm512_mask_cmp_pd_mask(g, q, _mm512_set1_pd(kAtanHuge), _CMP_LT_OQ);
  general = g;
  // atan_poly(q), q > 0: the interval of s_atan.c's reduction.
  const __mmask8 r0 = _mm512_cmp_pd_mask(q, _mm512_set1_pd(kAtanSplit0), _CMP_LT_OQ);
  const __mmask8 lt1 = _mm512_cmp_pd_mask(q, _mm512_set1_pd(kAtanSplit1), _CMP_LT_OQ);
  const __mmask8 lt2 = _mm512_cmp_pd_mask(q, _mm512_set1_pd(kAtanSplit2), _CMP_LT_OQ);
  const __mmask8 lt3 = _mm512_cmp_pd_mask(q, _mm512_set1_pd(kAtanSplit3), _CMP_LT_OQ);
  const __mmask8 r1 = lt1 & ~r0, r2 = lt2 & ~lt1, r3 = lt3 & ~lt2;
  const __m512d two = _mm512_set1_pd(2.0), one_half = _mm512_set1_pd(1.5);
  __m512d num = _mm512_set1_pd(-1.0), den = q;     // c = infinity: -1 / q
  num = _mm512_mask_sub_pd(num, r3, q, one_half);  // c = 3/2: (q - 1.5) / (1 + 1.5 q)
  den = _mm512_mask_add_pd(den, r3, one, _mm512_mul_pd(one_half, q));
  num = _mm512_mask_sub_pd(num, r2, q, one);  // c = 1: (q - 1) / (q + 1)
  den = _mm512_mask_add_pd(den, r2, q, one);
  num = _mm512_mask_sub_pd(num, r1, _mm512_mul_pd(two, q), one);  // c = 1/2: (2 q - 1) / (2 + q)
  den = _mm512_mask_add_pd(den, r1, two, q);
  num = _mm512_mask_mov_pd(num, r0, q);  // unreduced: q / 1
  den = _mm512_mask_mov_pd(den, r0, one);
  const __m512d t = _mm512_div_pd(num, den);
  __m512d hi = _mm512_set1_pd(kAtanHi3), lo = _mm512_set1_pd(kAtanLo3);
  hi = _mm512_mask_mov_pd(hi, r3, _mm512_set1_pd(kAtanHi2));
  lo = _mm512_mask_mov_pd(lo, r3, _mm512_set1_pd(kAtanLo2));
  hi = _mm512_mask_mov_pd(hi, r2, _mm512_set1_pd(kAtanHi1));
  lo = _mm512_mask_mov_pd(lo, r2, _mm512_set1_pd(kAtanLo1));
  hi = _mm512_mask_mov_pd(hi, r1, _mm512_set1_pd(kAtanHi0));
  lo = _mm512_mask_mov_pd(lo, r1, _mm512_set1_pd(kAtanLo0));
  const __m512d z = _mm512_mul_pd(t, t);
  const __m512d w = _mm512_mul_pd(z, z);
  __m512d s1 = _mm512_add_pd(_mm512_set1_pd(kAtanT8), _mm512_mul_pd(w, _mm512_set1_pd(kAtanT10)));
  s1 = _mm512_add_pd(_mm512_set1_pd(kAtanT6), _mm512_mul_pd(w, s1));
  s1 = _mm512_add_pd(_mm512_set1_pd(kAtanT4), _mm512_mul_pd(w, s1));
  s1 = _mm512_add_pd(_mm512_set1_pd(kAtanT2), _mm512_mul_pd(w, s1));
  s1 = _mm512_mul_pd(z, _mm512_add_pd(_mm512_set1_pd(kAtanT0), _mm512_mul_pd(w, s1)));
  __m512d s2 = _mm512_add_pd(_mm512_set1_pd(kAtanT7), _mm512_mul_pd(w, _mm512_set1_pd(kAtanT9)));
  s2 = _mm512_add_pd(_mm512_set1_pd(kAtanT5), _mm512_mul_pd(w, s2));
  s2 = _mm512_add_pd(_mm512_set1_pd(kAtanT3), _mm512_mul_pd(w, s2));
  s2 = _mm512_mul_pd(w, _mm512_add_pd(_mm512_set1_pd(kAtanT1), _mm512_mul_pd(w, s2)));
  const __m512d ts = _mm512_mul_pd(t, _mm512_add_pd(s1, s2));
  const __m512d reduced = _mm512_sub_pd(hi, _mm512_sub_pd(_mm512_sub_pd(ts, lo), t));
  const __m512d at = _mm512_mask_mov_pd(reduced, r0, _mm512_sub_pd(t, ts));
  // atan2_poly's quadrant: x < 0 takes pi - (z - pi_lo), y < 0 the negative.
  const __mmask8 nx = _mm512_cmp_pd_mask(x, zero, _CMP_LT_OQ), ny = _mm512_cmp_pd_mask(y, zero, _CMP_LT_OQ);
  const __m512d left = _mm512_sub_pd(_mm512_set1_pd(kAtanPi), _mm512_sub_pd(at, _mm512_set1_pd(kAtanPiLo)));
  const __m512d a = _mm512_mask_mov_pd(at, nx, left);
  return _mm512_mask_mov_pd(a, ny, neg_lanes(a));
}

// wrap_angle in lanes where it needs no remainder (|a| <= 9); `general` gets those lanes.
SHOAL_TARGET_AVX512 inline __m512d wrap_lanes(__m512d a, __mmask8& general) {
  constexpr double kPi = std::numbers::pi, kTwoPi = 2.0 * std::numbers::pi;
  const __m512d pi = _mm512_set1_pd(kPi), two_pi = _mm512_set1_pd(kTwoPi);
  const __mmask8 above = _mm512_cmp_pd_mask(a, pi, _CMP_GT_OQ);
  const __mmask8 below = _mm512_cmp_pd_mask(a, pi, _CMP_LE_OQ) & _mm512_cmp_pd_mask(a, neg_lanes(pi), _CMP_LE_OQ);
  const __mmask8 inside = _mm512_cmp_pd_mask(a, neg_lanes(pi), _CMP_GT_OQ) & _mm512_cmp_pd_mask(a, pi, _CMP_LE_OQ);
  const __mmask8 up = _mm512_mask_cmp_pd_mask(above, a, _mm512_set1_pd(9.0), _CMP_LE_OQ);
  const __mmask8 down = _mm512_mask_cmp_pd_mask(below, a, _mm512_set1_pd(-9.0), _CMP_GE_OQ);
  general = inside | up | down;
  __m512d r = _mm512_mask_sub_pd(a, up, a, two_pi);
  r = _mm512_mask_add_pd(r, down, a, two_pi);
  // a = -2 pi: remainder keeps a's sign, -0.
  const __mmask8 minus_two_pi = _mm512_mask_cmp_pd_mask(down, a, neg_lanes(two_pi), _CMP_EQ_OQ);
  return _mm512_mask_mov_pd(r, minus_two_pi, _mm512_set1_pd(-0.0));
}

// Agents k .. k + 7 at once where they forage far from the predator (mode kForage, and with a
// predator an estimated distance above 2 r_p: area I) and the reunion looks no farther than R
// (so v^b = 0): the potential field (4.19) over the rows, slot by slot across the eight agents
// (each agent's pulls still added in row order), the food pull (4.9), the combination (4.24) and
// the reference (5.1), with every operation of potential_field, nav_begin and nav_end in the same
// order (intrinsics are never contracted), so the same bits. Returns the lanes it stored; the
// others (evading, captured, areas II-IV, and the rare arguments atan2_lanes and wrap_lanes leave
// out) are the caller's, one agent at a time, from the columns as they were.
SHOAL_TARGET_AVX512_POPCNT inline __mmask8 forage_lanes(const NavConstants& c, const NavigationView& v, std::size_t k) {
  const __m512d zero = _mm512_setzero_pd(), one = _mm512_set1_pd(1.0);
  const __m256i mode = _mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(v.mode.data() + k)));
  __mmask8 m = _mm256_cmpeq_epi32_mask(mode, _mm256_set1_epi32(static_cast<int>(Mode::kForage)));
  const __m512d x = _mm512_loadu_pd(v.x.data() + k), y = _mm512_loadu_pd(v.y.data() + k);
  if (c.predator != 0) {
    const __m512d rpx = _mm512_sub_pd(x, _mm512_loadu_pd(v.wp_x.data() + k));
    const __m512d rpy = _mm512_sub_pd(y, _mm512_loadu_pd(v.wp_y.data() + k));
    const __m512d d_p = _mm512_maskz_sqrt_pd(0xff, _mm512_add_pd(_mm512_mul_pd(rpx, rpx), _mm512_mul_pd(rpy, rpy)));
    m = _mm512_mask_cmp_pd_mask(m, d_p, _mm512_set1_pd(c.r_p), _CMP_NLT_UQ);       // no evasion
    m = _mm512_mask_cmp_pd_mask(m, d_p, _mm512_set1_pd(2.0 * c.r_p), _CMP_GT_OQ);  // area I
  }
  if (m == 0) return 0;
  // (4.19) over the rows, slot j of the eight at a time.
  const __m256i count = _mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(v.count.data() + k)));
  const auto n_max = static_cast<std::int32_t>(v.n_max);
  const __m256i slot0 = _mm256_mullo_epi32(_mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7), _mm256_set1_epi32(n_max));
  const std::int32_t* rows = v.neighbors.data() + k * v.n_max;
  const __m512d spacing = _mm512_set1_pd(c.spacing), min_d = _mm512_set1_pd(1e-12);
  __m512d sx = zero, sy = zero;
  __m256i used = _mm256_setzero_si256();
  for (std::int32_t j = 0; j < n_max; ++j) {
    const __mmask8 valid = _mm256_mask_cmpgt_epi32_mask(m, count, _mm256_set1_epi32(j));
    if (valid == 0) break;
    const __m256i ids = _mm256_mmask_i32gather_epi32(_mm256_setzero_si256(), valid,
                                                     _mm256_add_epi32(slot0, _mm256_set1_epi32(j)), rows, 4);
    const __m512d ex = _mm512_sub_pd(_mm512_mask_i32gather_pd(zero, valid, ids, v.x.data(), 8), x);
    const __m512d ey = _mm512_sub_pd(_mm512_mask_i32gather_pd(zero, valid, ids, v.y.data(), 8), y);
    const __m512d d = _mm512_maskz_sqrt_pd(valid, _mm512_add_pd(_mm512_mul_pd(ex, ex), _mm512_mul_pd(ey, ey)));
    const __mmask8 kept = _mm512_mask_cmp_pd_mask(valid, d, min_d, _CMP_NLT_UQ);  // NaN is kept
    const __m512d f = _mm512_sub_pd(one, _mm512_maskz_div_pd(kept, spacing, d));
    sx = _mm512_mask_add_pd(sx, kept, sx, _mm512_mul_pd(f, ex));
    sy = _mm512_mask_add_pd(sy, kept, sy, _mm512_mul_pd(f, ey));
    used = _mm256_mask_add_epi32(used, kept, used, _mm256_set1_epi32(1));
  }
  const __mmask8 any = _mm256_cmpgt_epi32_mask(used, _mm256_setzero_si256());
  const __m512d nused = _mm512_maskz_cvtepi32_pd(0xff, used);
  const __m512d dx = _mm512_maskz_div_pd(any, sx, nused), dy = _mm512_maskz_div_pd(any, sy, nused);
  // (4.9), softened: (w^f - x) / max(|w^f - x|, food_softening).
  const __m512d fx = _mm512_sub_pd(_mm512_loadu_pd(v.wf_x.data() + k), x);
  const __m512d fy = _mm512_sub_pd(_mm512_loadu_pd(v.wf_y.data() + k), y);
  const __m512d len = _mm512_maskz_sqrt_pd(0xff, _mm512_add_pd(_mm512_mul_pd(fx, fx), _mm512_mul_pd(fy, fy)));
  const __m512d soft = _mm512_set1_pd(c.food_softening);
  const __m512d scale = _mm512_mask_mov_pd(len, _mm512_cmp_pd_mask(len, soft, _CMP_LT_OQ), soft);
  const __mmask8 pulls = _mm512_cmp_pd_mask(scale, min_d, _CMP_GT_OQ);
  const __m512d ax = _mm512_maskz_div_pd(pulls, fx, scale), ay = _mm512_maskz_div_pd(pulls, fy, scale);
  // nav_end with v^b = (0, 0).
  const __mmask8 switched = _mm512_cmp_pd_mask(ax, zero, _CMP_NEQ_UQ) | _mm512_cmp_pd_mask(ay, zero, _CMP_NEQ_UQ);
  const __m512d li = _mm512_maskz_mov_pd(switched, _mm512_set1_pd(c.lambda));
  const __m512d alpha = _mm512_set1_pd(c.alpha), beta_b = _mm512_mul_pd(_mm512_set1_pd(c.beta), zero);
  const __m512d gamma = _mm512_set1_pd(c.gamma), rest = _mm512_sub_pd(one, li);
  __m512d vx = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(li, _mm512_add_pd(_mm512_mul_pd(alpha, ax), beta_b)),
                                           _mm512_mul_pd(rest, _mm512_loadu_pd(v.vg_x.data() + k))),
                             _mm512_mul_pd(gamma, dx));
  __m512d vy = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(li, _mm512_add_pd(_mm512_mul_pd(alpha, ay), beta_b)),
                                           _mm512_mul_pd(rest, _mm512_loadu_pd(v.vg_y.data() + k))),
                             _mm512_mul_pd(gamma, dy));
  const __m512d speed = _mm512_maskz_sqrt_pd(0xff, _mm512_add_pd(_mm512_mul_pd(vx, vx), _mm512_mul_pd(vy, vy)));
  const __m512d v_max = _mm512_set1_pd(c.v_max);
  const __mmask8 over = _mm512_cmp_pd_mask(speed, v_max, _CMP_GT_OQ);
  const __m512d s = _mm512_maskz_div_pd(over, v_max, speed);
  vx = _mm512_mask_mul_pd(vx, over, vx, s);
  vy = _mm512_mask_mul_pd(vy, over, vy, s);
  const __m512d vd = _mm512_mask_mov_pd(speed, _mm512_cmp_pd_mask(v_max, speed, _CMP_LT_OQ), v_max);
  const __m512d thetad = _mm512_loadu_pd(v.thetad.data() + k);
  const __mmask8 moving = _mm512_mask_cmp_pd_mask(m, vd, min_d, _CMP_GT_OQ);
  __mmask8 turned = 0, wrapped = 0;
  const __m512d th_new = _mm512_mask_mov_pd(thetad, moving, atan2_lanes(vy, vx, moving, turned));
  const __m512d turn = wrap_lanes(_mm512_sub_pd(th_new, thetad), wrapped);
  const __m512d wd = _mm512_div_pd(turn, _mm512_set1_pd(c.dt));
  const __mmask8 done = m & ~(moving & ~turned) & wrapped;
  _mm512_mask_storeu_pd(v.delta_x.data() + k, done, dx);
  _mm512_mask_storeu_pd(v.delta_y.data() + k, done, dy);
  _mm512_mask_storeu_pd(v.v_x.data() + k, done, vx);
  _mm512_mask_storeu_pd(v.v_y.data() + k, done, vy);
  _mm512_mask_storeu_pd(v.vd.data() + k, done, vd);
  _mm512_mask_storeu_pd(v.wd.data() + k, done, wd);
  return done;
}

// Flattened: the lane functions are inlined here, where the target matches (an always_inline
// chain through the generic navigation_agents would not type-check its target). With the thesis
// scenes' reunion (no farther than R) eight agents at a time in forage_lanes, the rest one by one.
[[gnu::flatten]] SHOAL_TARGET_AVX512_POPCNT void navigation_range_avx512(const NavigationParams& p,
                                                                         const NavigationView& v, std::size_t begin,
                                                                         std::size_t end) {
  if (p.reunion_range > p.range) {
    navigation_agents<true>(p, v, begin, end);
    return;
  }
  const NavConstants c = constants(p);
  std::size_t k = begin;
  for (; k + 8 <= end; k += 8) {
    for (std::size_t j = k + kAhead; j < k + kAhead + 8 && j < end; ++j) prefetch_row(v, j);
    const unsigned done = forage_lanes(c, v, k);
    for (unsigned rest = ~done & 0xffu; rest != 0; rest &= rest - 1)
      navigation_agent<true>(c, p, v, k + static_cast<unsigned>(__builtin_ctz(rest)));
  }
  for (; k < end; ++k) navigation_agent<true>(c, p, v, k);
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
