#include "sim/metrics.hpp"

#include <atomic>
#include <cmath>
#include <limits>
#include <memory>
#include <numeric>
#include <span>
#include <vector>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "kernels/agent_math.hpp"
#include "kernels/grid.hpp"
#include "kernels/grid_lanes.hpp"
#include "kernels/isa.hpp"
#include "kernels/metrics_agent.hpp"
#include "kernels/parallel.hpp"
#include "kernels/sincos.hpp"
#include "kernels/types.hpp"
#include "kernels/unicycle.hpp"

namespace shoal::sim {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Union-find over grid entries (or agent ids) that several threads join into at once: roots
// always link under the smaller root by compare-and-swap, so no cycle can form. Only the
// partition is read, and the partition of a graph is unique, so the component count does not
// depend on the order of joins. [A two-phase variant, plain stores inside a block and the pairs
// leaving it kept for a locked second phase, measured no faster (round 9) and needs memory for
// the kept pairs that grows with the square of a crowded window.]
class ConcurrentSets {
 public:
  // Uninitialised storage, then every slot its own set in parallel (no zero fill first).
  explicit ConcurrentSets(std::size_t n) : parent_(new std::int32_t[n]) {
    kernels::for_blocks(n, [&](std::size_t, std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) parent_[i] = static_cast<std::int32_t>(i);
    });
  }
  std::int32_t find(std::int32_t a) {
    for (;;) {
      std::int32_t p = ref(a).load(std::memory_order_relaxed);
      if (p == a) return a;
      const std::int32_t g = ref(p).load(std::memory_order_relaxed);
      if (g != p) ref(a).compare_exchange_weak(p, g, std::memory_order_relaxed);  // path halving
      a = g;
    }
  }
  /// Joins the sets of a and b; returns the root of the joined set (as seen by this thread).
  std::int32_t join(std::int32_t a, std::int32_t b) {
    for (;;) {
      a = find(a);
      b = find(b);
      if (a == b) return a;
      if (a < b) std::swap(a, b);
      std::int32_t expected = a;  // a is a root (larger id): hang it under b if it still is one
      if (ref(a).compare_exchange_strong(expected, b, std::memory_order_acq_rel)) return b;
    }
  }
  /// Whether t's parent is `root`: then t is in root's set (parents only ever move to an
  /// ancestor, so a stale read can only say no).
  bool under(std::int32_t t, std::int32_t root) { return ref(t).load(std::memory_order_relaxed) == root; }
  /// After every join: whether slot a is the root of its set.
  bool is_root(std::int32_t a) const { return parent_[a] == a; }

 private:
  std::atomic_ref<std::int32_t> ref(std::int32_t i) { return std::atomic_ref<std::int32_t>(parent_[i]); }
  std::unique_ptr<std::int32_t[]> parent_;
};

using Partial = MetricsPartial;

// Per-agent sums of agents [b, e) (id order, so the agent's own columns stream): modes, centroid,
// reach, polarisation, tracking errors, predator distance. The headings' cos and sin once, for both
// the velocity and the tracking errors (5.15): per chunk of kChunk agents in one branch-free loop
// first (sincos_reduced vectorises; a heading beyond kSincosPolyLimit takes sincos_poly's libm path
// below), then the sums in id order. One copy per instruction set, as the kNN query's.
constexpr std::size_t kChunk = 64;

[[gnu::always_inline]] inline void agent_sums_chunks(const MetricsInput& in, std::size_t b, std::size_t e, Partial& q) {
  const FleetState& s = in.s;
  const SceneParams& p = in.p;
  const double reach2 = p.food.reach_radius * p.food.reach_radius;
  double sn[kChunk], cs[kChunk];
  for (std::size_t c0 = b; c0 < e; c0 += kChunk) {
    const std::size_t m = std::min(kChunk, e - c0);
    const double* __restrict theta = s.theta.data() + c0;
#pragma omp simd
    for (std::size_t j = 0; j < m; ++j) kernels::sincos_reduced(theta[j], sn[j], cs[j]);
    for (std::size_t j = 0; j < m; ++j) {
      const std::size_t i = c0 + j;
      const auto mode = static_cast<kernels::Mode>(s.mode[i]);
      if (mode == kernels::Mode::kCaptured) {
        ++q.captured;
        continue;
      }
      (mode == kernels::Mode::kEvade ? q.evade : q.forage) += 1;
      ++q.active;
      q.cx += s.x[i];
      q.cy += s.y[i];
      const double fx = s.x[i] - p.food.x, fy = s.y[i] - p.food.y;
      if (fx * fx + fy * fy <= reach2) ++q.reached;
      double si = sn[j], ci = cs[j];
      if (!(std::fabs(theta[j]) < kernels::kSincosPolyLimit)) kernels::sincos_poly(theta[j], si, ci);
      double vx, vy, zx, zy, zt;
      kernels::metrics_agent_terms_sc(s.x[i], s.y[i], theta[j], si, ci, s.u1[i], s.xd[i], s.yd[i], s.thetad[i], vx, vy,
                                      zx, zy, zt);
      q.vx += vx;
      q.vy += vy;
      q.vsum += std::fabs(s.u1[i]);
      q.zx2 += zx * zx;
      q.zy2 += zy * zy;
      q.zt2 += zt * zt;
      if (s.predator.active) {
        const double dx = s.x[i] - s.predator.x, dy = s.y[i] - s.predator.y;
        q.min_pred2 = std::min(q.min_pred2, dx * dx + dy * dy);
      }
    }
  }
}

void agent_sums(const MetricsInput& in, std::size_t b, std::size_t e, Partial& q) { agent_sums_chunks(in, b, e, q); }

#if defined(__x86_64__)
SHOAL_TARGET_AVX512 void agent_sums_avx512(const MetricsInput& in, std::size_t b, std::size_t e, Partial& q) {
  agent_sums_chunks(in, b, e, q);
}
#endif

// docs/model.md s9: | |x_l - x_k| - r | over the neighbour rows (of the last navigation step, at the
// current positions) of the active agents [b, e), in id order, so the rows stream. Slot j of a row
// adds into accumulator j % kSpacingLanes and the accumulators are summed in lane order at the
// block's end: the AVX-512 copy then adds a whole row at once, and the sum does not depend on the
// grid's entry order. Pairs within r +- eps count into the band of (4.16)/(5.28).
constexpr std::size_t kSpacingLanes = 8;

double spacing_total(const double (&acc)[kSpacingLanes]) {
  double t = 0;
  for (const double a : acc) t += a;
  return t;
}

void spacing_rows(const FleetState& s, std::span<const std::int32_t> nb, std::size_t stride, double r, double eps,
                  std::size_t b, std::size_t e, Partial& q) {
  const auto captured = static_cast<std::uint8_t>(kernels::Mode::kCaptured);
  double acc[kSpacingLanes] = {};
  for (std::size_t i = b; i < e; ++i) {
    if (s.mode[i] == captured) continue;
    for (std::size_t j = 0; j < stride; ++j) {
      const std::int32_t l = nb[i * stride + j];
      if (l < 0) break;
      const double err = kernels::metrics_spacing_err(s.x[i], s.y[i], s.x[l], s.y[l], r);
      acc[j % kSpacingLanes] += err;
      if (err <= eps) ++q.in_band;  // (4.16)/(5.28): r - eps <= |x_l - x_k| <= r + eps
      ++q.spacing_pairs;
    }
  }
  q.spacing_sum = spacing_total(acc);
}

// Pairs of active agents closer than R, each once: for the grid entries [b, e) (sorted order, so
// consecutive entries read the same cells), the partners in the entry's own cell row with a larger
// sorted index and those in the rows above it in the window. Every point's window holds every
// point within R of it (for_each_within's padding), so a pair in two rows is met from the lower
// one and a pair in one row from its later entry: exactly once, half the distance tests of a full
// window per entry. visit(k, t, d2) gets the two entries' sorted indices (cell order: the union-find
// over them then touches nearby memory, where agent ids of neighbours are scattered).
template <class Visit>
void grid_pairs(const FleetState& s, const kernels::GridView& g, double range, std::size_t b, std::size_t e,
                Visit&& visit) {
  const double r2 = range * range;
  const auto captured = static_cast<std::uint8_t>(kernels::Mode::kCaptured);
  const double* __restrict ex = g.x.data();
  const double* __restrict ey = g.y.data();
  const std::int32_t* __restrict eid = g.id.data();
  for (std::size_t k = b; k < e; ++k) {
    const auto i = static_cast<std::size_t>(eid[k]);
    if (s.mode[i] == captured) continue;
    const double qx = ex[k], qy = ey[k];
    const double px = kernels::detail::window_pad(qx, range), py = kernels::detail::window_pad(qy, range);
    const std::int64_t x0 = kernels::cell_coord(qx - px, g.inv_cell), x1 = kernels::cell_coord(qx + px, g.inv_cell);
    const std::int64_t y1 = kernels::cell_coord(qy + py, g.inv_cell);
    const std::int64_t own = g.cy[k];
    const auto self = static_cast<std::int32_t>(k);
    auto test = [&](std::int32_t t) {
      const double dx = ex[t] - qx, dy = ey[t] - qy;
      const double d2 = dx * dx + dy * dy;
      if (d2 < r2) visit(k, static_cast<std::size_t>(t), d2);
    };
    kernels::detail::scan_row(g, own, x0, x1, [&](std::int32_t t) {
      if (t > self) test(t);
    });
    for (std::int64_t cy = own + 1; cy <= y1; ++cy) kernels::detail::scan_row(g, cy, x0, x1, test);
  }
}

// Without a cell list (no navigation): the plain double loop over agents [b, e), pairs i < j.
template <class Visit>
void plain_pairs(const FleetState& s, double range, std::size_t b, std::size_t e, Visit&& visit) {
  const double r2 = range * range;
  const auto captured = static_cast<std::uint8_t>(kernels::Mode::kCaptured);
  for (std::size_t i = b; i < e; ++i) {
    if (s.mode[i] == captured) continue;
    for (std::size_t j = i + 1; j < s.n; ++j) {
      if (s.mode[j] == captured) continue;
      const double dx = s.x[j] - s.x[i], dy = s.y[j] - s.y[i], d2 = dx * dx + dy * dy;
      if (d2 < r2) visit(i, j, d2);
    }
  }
}

#if defined(__x86_64__)

// grid_pairs in AVX-512 lanes: the same half windows cut into the same runs, 8 partners tested at
// a time (the same d2 expression; intrinsics are never contracted), the pair results folded in
// lanes. What a pair contributes does not depend on the order pairs are met in (a minimum, a
// count, a union of sets), so the row is bitwise grid_pairs'. Two consecutive entries with the
// same half window (most of a cell's) are scanned in one pass over its runs: the loads and the
// cell test once, two independent chains of tests and partner lists.

// The half window of an entry at (qx, qy) in cell row `own`, as grid_pairs computes it: the
// columns of its window (cell_window's), the rows from its own up. (grid_pairs keeps its own
// spelling: through this helper its scalar pass measured 2 % more instructions.)
inline kernels::detail::CellWindow half_window(double qx, double qy, std::int64_t own, double inv_cell, double range) {
  const double px = kernels::detail::window_pad(qx, range), py = kernels::detail::window_pad(qy, range);
  return {kernels::cell_coord(qx - px, inv_cell), kernels::cell_coord(qx + px, inv_cell), own,
          kernels::cell_coord(qy + py, inv_cell)};
}

constexpr std::size_t kPartners = 248;  // a partner list's fill mark; one vector of room above it

// One entry's half-window scan: its position and sorted index, the root of its set, and its
// partners in a list (compressed in, branch-free) joined after the window or when the list fills:
// a partner whose parent is already the root is in its set.
struct PairQuery {
  __m512d qx, qy;
  __m256i self;
  std::int32_t root;
  std::size_t np;
  std::int32_t partners[kPartners + 8];
};

SHOAL_TARGET_AVX512_POPCNT inline void pair_start(PairQuery& q, const kernels::GridView& g, std::size_t k,
                                                  ConcurrentSets& sets) {
  q.qx = _mm512_set1_pd(g.x[k]);
  q.qy = _mm512_set1_pd(g.y[k]);
  q.self = _mm256_set1_epi32(static_cast<std::int32_t>(k));
  q.root = sets.find(static_cast<std::int32_t>(k));
  q.np = 0;
}

inline void pair_flush(PairQuery& q, ConcurrentSets& sets) {
  for (std::size_t j = 0; j < q.np; ++j)
    if (!sets.under(q.partners[j], q.root)) q.root = sets.join(q.root, q.partners[j]);
  q.np = 0;
}

// The runs of the half window of the Q entries [k, k + Q) (the same window, so the same runs),
// own their cell row: in it only the later entries of each.
template <int Q>
SHOAL_TARGET_AVX512_POPCNT inline void pair_scan(PairQuery (&qs)[Q], const kernels::GridView& g,
                                                 const kernels::detail::CellRun* runs, std::size_t nr, std::int64_t own,
                                                 __m512d vr2, __m512d vsafe2, __m512d& vmin, std::int64_t& close,
                                                 ConcurrentSets& sets) {
  const double* __restrict ex = g.x.data();
  const double* __restrict ey = g.y.data();
  const std::int32_t* __restrict ecx = g.cx.data();
  const std::int32_t* __restrict ecy = g.cy.data();
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  for (std::size_t r = 0; r < nr; ++r) {
    const kernels::detail::CellRun run = runs[r];
    const bool own_row = run.row == own;
    const kernels::detail::RunCells cells = kernels::detail::run_cells(run);
    for (std::int32_t t = run.r0; t < run.r1; t += 8) {
      const __mmask8 m = kernels::detail::run_tail(t, run.r1);
      const __m512d x = _mm512_maskz_loadu_pd(m, ex + t);
      const __m512d y = _mm512_maskz_loadu_pd(m, ey + t);
      const __m256i index = _mm256_add_epi32(_mm256_set1_epi32(t), lane);
      const __mmask8 in = kernels::detail::in_run_cells(cells, m, _mm256_maskz_loadu_epi32(m, ecx + t),
                                                        _mm256_maskz_loadu_epi32(m, ecy + t));
      for (int i = 0; i < Q; ++i) {
        PairQuery& q = qs[i];
        const __m512d dx = _mm512_sub_pd(x, q.qx);
        const __m512d dy = _mm512_sub_pd(y, q.qy);
        const __m512d d2 = _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy));
        __mmask8 hit = _mm512_mask_cmp_pd_mask(in, d2, vr2, _CMP_LT_OQ);
        // In the entry's own row only the later entries (t > k).
        if (own_row) hit &= _mm256_cmpgt_epi32_mask(index, q.self);
        vmin = _mm512_mask_min_pd(vmin, hit, vmin, d2);
        close += __builtin_popcount(_mm512_mask_cmp_pd_mask(hit, d2, vsafe2, _CMP_LT_OQ));
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(q.partners + q.np), _mm256_maskz_compress_epi32(hit, index));
        q.np += static_cast<std::size_t>(__builtin_popcount(hit));
        if (q.np > kPartners) pair_flush(q, sets);
      }
    }
  }
}

SHOAL_TARGET_AVX512_POPCNT void grid_pairs_avx512(const FleetState& s, const kernels::GridView& g, double range,
                                                  double safety2, std::size_t b, std::size_t e, ConcurrentSets& sets,
                                                  Partial& q) {
  const double r2 = range * range;
  const auto captured = static_cast<std::uint8_t>(kernels::Mode::kCaptured);
  const double* __restrict ex = g.x.data();
  const double* __restrict ey = g.y.data();
  const std::int32_t* __restrict eid = g.id.data();
  const std::int32_t* __restrict ecy = g.cy.data();
  const double inv_cell = g.inv_cell;
  auto half_of = [&](std::size_t k) { return half_window(ex[k], ey[k], ecy[k], inv_cell, range); };
  const __m512d vr2 = _mm512_set1_pd(r2), vsafe2 = _mm512_set1_pd(safety2);
  __m512d vmin = _mm512_set1_pd(kInf);
  std::int64_t close = 0;
  // Entry k's half window and its runs, kept for the entries after it with the same one.
  constexpr std::size_t kPairRuns = 160;
  kernels::detail::CellRun runs[kPairRuns];
  std::size_t nr = 0, total = 0;
  bool runs_ok = false;
  kernels::detail::CellWindow held;
  std::size_t ahead_k = e;  // the entry whose half window is `ahead`
  kernels::detail::CellWindow ahead;
  PairQuery one[1], two[2];
  for (std::size_t k = b; k < e;) {
    if (s.mode[static_cast<std::size_t>(eid[k])] == captured) {
      ++k;
      continue;
    }
    const kernels::detail::CellWindow h = ahead_k == k ? ahead : half_of(k);
    if (!(h == held)) {
      held = h;
      runs_ok = kernels::detail::window_runs(g, h, runs, kPairRuns, nr, total);
    }
    if (!runs_ok) {
      // A half window of more runs than kPairRuns (a range far wider than the cells): the entry's
      // pairs one at a time.
      grid_pairs(s, g, range, k, k + 1, [&](std::size_t i, std::size_t j, double d2) {
        q.min_pair2 = std::min(q.min_pair2, d2);
        if (d2 < safety2) ++q.close;
        sets.join(static_cast<std::int32_t>(i), static_cast<std::int32_t>(j));
      });
      ++k;
      continue;
    }
    if (k + 1 < e && s.mode[static_cast<std::size_t>(eid[k + 1])] != captured) {
      ahead = half_of(k + 1);
      ahead_k = k + 1;
    }
    if (ahead_k == k + 1 && ahead == h) {
      pair_start(two[0], g, k, sets);
      pair_start(two[1], g, k + 1, sets);
      pair_scan<2>(two, g, runs, nr, h.y0, vr2, vsafe2, vmin, close, sets);
      pair_flush(two[0], sets);
      pair_flush(two[1], sets);
      k += 2;
    } else {
      pair_start(one[0], g, k, sets);
      pair_scan<1>(one, g, runs, nr, h.y0, vr2, vsafe2, vmin, close, sets);
      pair_flush(one[0], sets);
      ++k;
    }
  }
  alignas(64) double lanes_min[8];
  _mm512_store_pd(lanes_min, vmin);
  for (const double d2 : lanes_min) q.min_pair2 = std::min(q.min_pair2, d2);
  q.close += close;
}

// spacing_rows in AVX-512 lanes: a row's slots j, j + 1, ... j + 7 at once (the accumulators are
// the lanes), the neighbours' positions gathered, hypot_poly's unscaled path (the same IEEE
// operations) where the larger side is in [2^-500, 2^500], and the scalar function in the rare
// lanes outside it; bitwise spacing_rows'.
SHOAL_TARGET_AVX512_POPCNT void spacing_rows_avx512(const FleetState& s, std::span<const std::int32_t> nb,
                                                    std::size_t stride, double r, double eps, std::size_t b,
                                                    std::size_t e, Partial& q) {
  const auto captured = static_cast<std::uint8_t>(kernels::Mode::kCaptured);
  const double* __restrict x = s.x.data();
  const double* __restrict y = s.y.data();
  const __m512d vr = _mm512_set1_pd(r), veps = _mm512_set1_pd(eps);
  const __m512d big = _mm512_set1_pd(kernels::kHypotBig), tiny = _mm512_set1_pd(kernels::kHypotSmall);
  __m512d acc = _mm512_setzero_pd();
  std::int64_t in_band = 0, pairs = 0;
  for (std::size_t i = b; i < e; ++i) {
    if (s.mode[i] == captured) continue;
    const __m512d xi = _mm512_set1_pd(x[i]), yi = _mm512_set1_pd(y[i]);
    for (std::size_t j = 0; j < stride; j += kSpacingLanes) {
      const std::size_t left = stride - j;
      const auto slots = static_cast<__mmask8>(left >= 8 ? 0xffu : (1u << left) - 1u);
      const __m256i l = _mm256_maskz_loadu_epi32(slots, nb.data() + i * stride + j);
      // The row ends at its first -1: the lanes before it.
      const auto ended = static_cast<unsigned>(_mm256_mask_cmplt_epi32_mask(slots, l, _mm256_setzero_si256())) |
                         (~static_cast<unsigned>(slots) & 0x1ffu);
      const auto m = static_cast<__mmask8>((1u << __builtin_ctz(ended)) - 1u);
      if (m == 0) break;
      const __m512d xl = _mm512_mask_i32gather_pd(_mm512_setzero_pd(), m, l, x, 8);
      const __m512d yl = _mm512_mask_i32gather_pd(_mm512_setzero_pd(), m, l, y, 8);
      const __m512d a = _mm512_abs_pd(_mm512_sub_pd(xl, xi));
      const __m512d c = _mm512_abs_pd(_mm512_sub_pd(yl, yi));
      const __m512d hi = _mm512_maskz_max_pd(m, a, c);
      const __m512d h = _mm512_maskz_sqrt_pd(m, _mm512_add_pd(_mm512_mul_pd(a, a), _mm512_mul_pd(c, c)));
      __m512d err = _mm512_abs_pd(_mm512_sub_pd(h, vr));
      // Both sides <= 2^500 (not NaN: max_pd would hide one) and the larger >= 2^-500.
      const __mmask8 plain = _mm512_mask_cmp_pd_mask(m, a, big, _CMP_LE_OQ) & _mm512_cmp_pd_mask(c, big, _CMP_LE_OQ) &
                             _mm512_cmp_pd_mask(hi, tiny, _CMP_GE_OQ);
      if (plain != m) {
        alignas(64) double lane_err[8];
        alignas(32) std::int32_t lane_id[8];
        _mm512_store_pd(lane_err, err);
        _mm256_store_si256(reinterpret_cast<__m256i*>(lane_id), l);
        for (unsigned bits = m & ~plain; bits != 0; bits &= bits - 1) {
          const int k = __builtin_ctz(bits);
          const auto t = static_cast<std::size_t>(lane_id[k]);
          lane_err[k] = kernels::metrics_spacing_err(x[i], y[i], x[t], y[t], r);
        }
        err = _mm512_load_pd(lane_err);
      }
      acc = _mm512_mask_add_pd(acc, m, acc, err);
      in_band += __builtin_popcount(_mm512_mask_cmp_pd_mask(m, err, veps, _CMP_LE_OQ));
      pairs += __builtin_popcount(m);
      if (m != slots) break;
    }
  }
  alignas(64) double lanes[kSpacingLanes];
  _mm512_store_pd(lanes, acc);
  q.spacing_sum = spacing_total(lanes);
  q.in_band += in_band;
  q.spacing_pairs += pairs;
}

#endif

}  // namespace

StepMetrics cpu_metrics(const MetricsInput& in) { return cpu_metrics_isa(in, kernels::SimdIsa::kAuto); }

StepMetrics cpu_metrics_isa(const MetricsInput& in, kernels::SimdIsa isa) {
  const bool lanes = kernels::resolve_simd_isa(isa) == kernels::SimdIsa::kAvx512;
  const FleetState& s = in.s;
  const SceneParams& p = in.p;
  const kernels::GridView& g = in.grid;
  const double safety2 = p.metrics.safety_distance * p.metrics.safety_distance;
  const auto captured = static_cast<std::uint8_t>(kernels::Mode::kCaptured);

  const double range = p.navigation.range;
  const auto nb = in.neighbors;
  const std::size_t stride = nb.empty() ? 0 : nb.size() / s.n;
  const double spacing = p.navigation.spacing;
  // Partials per block of agents (own columns and neighbour rows, in id order) and per block of
  // grid entries (pairs, in cell order), each combined in block order: thread-count independent.
  const std::size_t entries = g.ok ? g.size() : s.n;
  std::vector<Partial> part(kernels::block_count(s.n)), pair_part(kernels::block_count(entries));
  // Sets over grid entries (cell order) with a cell list, else over agent ids.
  ConcurrentSets sets(entries);
  kernels::for_blocks(s.n, [&](std::size_t blk, std::size_t b, std::size_t e) {
#if defined(__x86_64__)
    if (lanes) {
      agent_sums_avx512(in, b, e, part[blk]);
      spacing_rows_avx512(s, nb, stride, spacing, p.metrics.epsilon, b, e, part[blk]);
      return;
    }
#endif
    agent_sums(in, b, e, part[blk]);
    spacing_rows(s, nb, stride, spacing, p.metrics.epsilon, b, e, part[blk]);
  });
  kernels::for_blocks(entries, [&](std::size_t blk, std::size_t b, std::size_t e) {
    Partial& q = pair_part[blk];
    auto visit = [&](std::size_t i, std::size_t j, double d2) {
      q.min_pair2 = std::min(q.min_pair2, d2);
      if (d2 < safety2) ++q.close;
      sets.join(static_cast<std::int32_t>(i), static_cast<std::int32_t>(j));
    };
    if (!g.ok) {
      plain_pairs(s, range, b, e, visit);
      return;
    }
#if defined(__x86_64__)
    if (lanes) {
      grid_pairs_avx512(s, g, range, safety2, b, e, sets, q);
      return;
    }
#endif
    grid_pairs(s, g, range, b, e, visit);
  });
  // Roots are counted after every join has finished.
  // A grid entry or agent counts when it is not captured; agents outside the grid are all captured.
  kernels::for_blocks(entries, [&](std::size_t blk, std::size_t b, std::size_t e) {
    for (std::size_t k = b; k < e; ++k) {
      const std::size_t i = g.ok ? static_cast<std::size_t>(g.id[k]) : k;
      if (s.mode[i] != captured && sets.is_root(static_cast<std::int32_t>(k))) ++pair_part[blk].roots;
    }
  });

  return metrics_from_partials(in, part, pair_part);
}

StepMetrics metrics_from_partials(const MetricsInput& in, std::span<const MetricsPartial> agent_blocks,
                                  std::span<const MetricsPartial> entry_blocks) {
  const FleetState& s = in.s;
  const SceneParams& p = in.p;
  Partial t;
  auto add = [&t](const Partial& q) {
    t.cx += q.cx, t.cy += q.cy, t.vx += q.vx, t.vy += q.vy, t.vsum += q.vsum;
    t.zx2 += q.zx2, t.zy2 += q.zy2, t.zt2 += q.zt2, t.spacing_sum += q.spacing_sum, t.in_band += q.in_band;
    t.min_pred2 = std::min(t.min_pred2, q.min_pred2);
    t.min_pair2 = std::min(t.min_pair2, q.min_pair2);
    t.reached += q.reached, t.active += q.active, t.forage += q.forage, t.evade += q.evade;
    t.captured += q.captured, t.close += q.close, t.spacing_pairs += q.spacing_pairs, t.roots += q.roots;
  };
  for (const Partial& q : agent_blocks) add(q);
  for (const Partial& q : entry_blocks) add(q);

  StepMetrics m;
  m.step = in.step;
  m.t = in.t;
  m.forage = t.forage;
  m.evade = t.evade;
  m.captured = t.captured;
  const double na = static_cast<double>(t.active);
  if (t.active > 0 && p.navigation.enabled) {
    m.centroid_food_dist = kernels::hypot_poly(t.cx / na - p.food.x, t.cy / na - p.food.y);
    m.reach_fraction = static_cast<double>(t.reached) / static_cast<double>(s.n);
  } else {
    m.centroid_food_dist = m.reach_fraction = kNaN;
  }
  m.polarization = t.vsum > 0 ? kernels::hypot_poly(t.vx, t.vy) / t.vsum : kNaN;
  m.rms_zx = t.active ? std::sqrt(t.zx2 / na) : kNaN;
  m.rms_zy = t.active ? std::sqrt(t.zy2 / na) : kNaN;
  m.rms_ztheta = t.active ? std::sqrt(t.zt2 / na) : kNaN;
  m.min_predator_dist = s.predator.active ? std::sqrt(t.min_pred2) : kNaN;
  m.captures = in.captures;
  m.spacing_error = t.spacing_pairs ? t.spacing_sum / static_cast<double>(t.spacing_pairs) : kNaN;
  m.spacing_in_band = t.spacing_pairs ? static_cast<double>(t.in_band) / static_cast<double>(t.spacing_pairs) : kNaN;
  m.close_pairs = t.close;
  m.components = t.roots;
  // Pairs farther than R are not visited: with none closer the minimum is "more than R", NaN.
  m.min_pair_dist = std::isfinite(t.min_pair2) ? std::sqrt(t.min_pair2) : kNaN;
  return m;
}

}  // namespace shoal::sim
