// The kNN query (kernels/neighbors.hpp): the shared-window candidate walk, the scalar ranks and
// the AVX2 and AVX-512 lane queries. Over 600 lines on purpose: the three paths share the
// candidate gathering and the inline helpers of the anonymous namespace below, which a split
// would have to expose in a header that only this file needs.
#include "kernels/neighbors.hpp"

#include <algorithm>
#include <limits>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "kernels/grid_lanes.hpp"
#include "kernels/isa.hpp"
#include "kernels/parallel.hpp"
#include "kernels/types.hpp"

namespace shoal::kernels {

namespace {

// Candidates gathered once per distinct query window and shared by the consecutive (sorted, so
// mostly same-cell) queries that have the same window: the cell filter, the bucket lookups and the
// scattered reads are paid once per cell instead of once per agent. About 20 candidates at the
// fleet's density; a crowded window past this capacity takes the direct path instead.
constexpr std::size_t kCandidates = 512;

// Up to this many accepted candidates are ordered by counting ranks (quadratic but branch-free).
constexpr std::size_t kRankSort = 24;

struct Candidates {
  double x[kCandidates], y[kCandidates];
  std::int32_t id[kCandidates];
  std::size_t n = 0;
  bool valid = false;  // n entries hold the window below
  std::int64_t x0 = 0, x1 = -1, y0 = 0, y1 = -1;
};

// (a_d2, a_id) < (b_d2, b_id) lexicographically.
inline bool before(double a_d2, std::int32_t a_id, double b_d2, std::int32_t b_id) {
  return a_d2 < b_d2 || (a_d2 == b_d2 && a_id < b_id);
}

// Keeps the n_max smallest (d2, id) of the offered candidates, sorted, in (d2s, row): the kept set
// and its order are a function of the candidate set alone, not of the order it is offered in.
struct TopK {
  double* d2s;
  std::int32_t* row;
  std::size_t n_max, k = 0;
  void offer(double d2, std::int32_t id) {
    if (k == n_max && !before(d2, id, d2s[k - 1], row[k - 1])) return;
    std::size_t j = k < n_max ? k++ : n_max - 1;
    while (j > 0 && before(d2, id, d2s[j - 1], row[j - 1])) {
      d2s[j] = d2s[j - 1];
      row[j] = row[j - 1];
      --j;
    }
    d2s[j] = d2;
    row[j] = id;
  }
};

// The query of neighbors_range, inlined into one copy per instruction set (below).
[[gnu::always_inline]] inline void query_range(const NeighborParams& p, const GridView& g, const NeighborView& v,
                                               std::size_t begin, std::size_t end) {
  const std::size_t n_max = p.n_max;
  const double radius = p.radius;
  if (n_max == 0 || n_max > kMaxNearest || !(radius >= 0.0)) {
    // Nothing can be kept (the driver reports a bad n_max): leave well-formed empty rows.
    for (std::size_t s = begin; s < end; ++s) {
      const auto self = static_cast<std::size_t>(g.id[s]);
      for (std::size_t j = 0; j < n_max && n_max <= kMaxNearest; ++j) v.neighbors[self * n_max + j] = -1;
      v.count[self] = 0;
    }
    return;
  }
  const double r2 = radius * radius;
  const std::int32_t* __restrict eid = g.id.data();
  const double* __restrict ex = g.x.data();
  const double* __restrict ey = g.y.data();
  std::int32_t* __restrict out = v.neighbors.data();
  std::uint8_t* __restrict cnt = v.count.data();
  double d2s[kMaxNearest];
  double d2c[kCandidates], sel_d2[kCandidates];
  std::int32_t sel_id[kCandidates];
  const std::int32_t* __restrict gstart = g.start.data();
  const std::int32_t* __restrict ecx = g.cx.data();
  const std::int32_t* __restrict ecy = g.cy.data();
  std::int32_t ranked[kRankSort];
  Candidates c;
  for (std::size_t s = begin; s < end; ++s) {
    const std::int32_t self = eid[s];
    const double qx = ex[s], qy = ey[s];
    TopK top{d2s, out + static_cast<std::size_t>(self) * n_max, n_max};
    // The window for_each_within would use.
    const detail::CellWindow w = detail::cell_window(g, qx, qy, radius);
    const std::int64_t x0 = w.x0, x1 = w.x1, y0 = w.y0, y1 = w.y1;
    const bool small = w.cells() <= 64.0;
    if (small && !(c.valid && x0 == c.x0 && x1 == c.x1 && y0 == c.y0 && y1 == c.y1)) {
      c.n = 0;
      c.valid = true;
      c.x0 = x0, c.x1 = x1, c.y0 = y0, c.y1 = y1;
      // scan_row's runs (the same entries in the same order), copied branch-free: every entry of
      // a run is written and kept only if its cell is in the window (a colliding tile's is not);
      // the capacity is checked once per run. The filter almost always passes, and a branch on it
      // and on the capacity per entry cost more than the copy.
      std::size_t n = 0;
      for (std::int64_t cy = y0; cy <= y1 && c.valid; ++cy) {
        const auto row = static_cast<std::int32_t>(cy);
        std::int64_t cc = x0;
        while (cc <= x1) {
          const std::int64_t tile_end = (cc & ~static_cast<std::int64_t>(kTileSide - 1)) + (kTileSide - 1);
          const std::int64_t ce = tile_end < x1 ? tile_end : x1;
          const std::uint32_t b0 = cell_bucket(static_cast<std::int32_t>(cc), row, g.log2_table);
          const std::uint32_t b1 = b0 + static_cast<std::uint32_t>(ce - cc);
          const auto lo = static_cast<std::uint32_t>(cc), span = static_cast<std::uint32_t>(ce - cc);
          const std::int32_t r0 = gstart[b0], r1 = gstart[b1 + 1];
          if (n + static_cast<std::size_t>(r1 - r0) > kCandidates) {
            c.valid = false;
            break;
          }
          for (std::int32_t e = r0; e < r1; ++e) {
            c.x[n] = ex[e];
            c.y[n] = ey[e];
            c.id[n] = eid[e];
            // cx in [lo, lo + span] as one unsigned test (wraps below lo).
            const bool in = (ecy[e] == row) & (static_cast<std::uint32_t>(ecx[e]) - lo <= span);
            n += static_cast<std::size_t>(in);
          }
          cc = ce + 1;
        }
      }
      c.n = n;
    }
    if (small && c.valid) {
      const std::size_t m = c.n;
      // Same distance expression as for_each_within and the reference (no contraction).
#pragma omp simd
      for (std::size_t j = 0; j < m; ++j) {
        const double dx = c.x[j] - qx;
        const double dy = c.y[j] - qy;
        d2c[j] = dx * dx + dy * dy;
      }
      // Branch-free compaction of the accepted candidates (the accept test is unpredictable).
      std::size_t a = 0;
      for (std::size_t j = 0; j < m; ++j) {
        sel_d2[a] = d2c[j];
        sel_id[a] = c.id[j];
        a += static_cast<std::size_t>((d2c[j] <= r2) & (c.id[j] != self));
      }
      if (a <= kRankSort) {
        // Few accepted: each one's rank is the count of those before it in (d2, id), a unique key
        // (ids are unique), so ranks are a permutation; no data-dependent branch until the write.
        for (std::size_t i = 0; i < a; ++i) {
          std::size_t rank = 0;
          for (std::size_t j = 0; j < a; ++j) {
            const bool ahead = (sel_d2[j] < sel_d2[i]) | ((sel_d2[j] == sel_d2[i]) & (sel_id[j] < sel_id[i]));
            rank += static_cast<std::size_t>(ahead);
          }
          ranked[rank] = sel_id[i];  // rank < a <= kRankSort
        }
        // One pass over the row (a random place in memory: its store misses dominate), -1 padded.
        top.k = a < n_max ? a : n_max;
        for (std::size_t j = 0; j < n_max; ++j) top.row[j] = j < top.k ? ranked[j] : -1;
        cnt[self] = static_cast<std::uint8_t>(top.k);
        continue;
      } else {
        for (std::size_t j = 0; j < a; ++j) top.offer(sel_d2[j], sel_id[j]);
      }
    } else {
      // Wide or crowded window: visit directly.
      for_each_within(g, qx, qy, radius, [&](std::int32_t id, double, double, double d2) {
        if (id != self) top.offer(d2, id);
      });
    }
    for (std::size_t j = top.k; j < n_max; ++j) top.row[j] = -1;
    cnt[self] = static_cast<std::uint8_t>(top.k);
  }
}

// One copy per instruction set: the same source, so the same operations in the same order (only
// compares, adds, subtracts and multiplies, no FMA enabled, -ffp-contract=off), hence the same
// rows; the wider copies run the distance and rank loops 4 or 8 lanes wide instead of 2.
void query_range_sse2(const NeighborParams& p, const GridView& g, const NeighborView& v, std::size_t begin,
                      std::size_t end) {
  query_range(p, g, v, begin, end);
}

SHOAL_TARGET_AVX2 void query_range_avx2(const NeighborParams& p, const GridView& g, const NeighborView& v,
                                        std::size_t begin, std::size_t end) {
  query_range(p, g, v, begin, end);
}

SHOAL_TARGET_AVX512 void query_range_avx512(const NeighborParams& p, const GridView& g, const NeighborView& v,
                                            std::size_t begin, std::size_t end) {
  query_range(p, g, v, begin, end);
}

#if defined(__x86_64__)

// The lane query (AVX-512 intrinsics), for n_max <= kLaneNearest. Per query, straight from the
// grid's runs (no candidate copy): 8 entries per step are loaded (masked at the run's end), their
// d2 = dx*dx + dy*dy computed by the same IEEE operations as the reference (separate multiplies
// and adds: intrinsics are never contracted), and the accepted ones (cell in the window, d2 <= r2,
// not self) compressed into a list. The list is ranked by (d2, id) in lanes: an entry's rank is
// the number of list entries before it (one masked vector compare per 8 and a popcount), a
// permutation since (d2, id) keys are unique, so no data-dependent branch orders the row.
constexpr std::size_t kLaneNearest = 8;    // one 256-bit vector of int32 ids per row
constexpr std::size_t kLaneRanked = 32;    // lists up to this length are ranked in lanes
constexpr std::size_t kLaneList = 4096;    // longer lists (a window this crowded) take query_range
constexpr std::size_t kLaneRuns = 160;     // runs of a window of <= 64 cells: <= 2 per cell row + slack
constexpr std::size_t kLanePrefetch = 16;  // queries ahead whose output row is prefetched

using detail::CellRun;
using detail::CellWindow;
using detail::in_run_cells;
using detail::run_cells;
using detail::run_tail;
using detail::RunCells;

// A query's window: the one for_each_within would use.
inline CellWindow window_of(const GridView& g, std::size_t s, double radius) {
  return detail::cell_window(g, g.x[s], g.y[s], radius);
}

// The rows are indexed by id, a random place in memory for sorted entries: the row and the count
// of the query kLanePrefetch after s are requested (for writing) so that their misses overlap.
inline void prefetch_row(const GridView& g, const NeighborView& v, std::size_t n_max, std::size_t s, std::size_t end) {
  if (s + kLanePrefetch < end) {
    const auto ahead = static_cast<std::size_t>(g.id[s + kLanePrefetch]);
    __builtin_prefetch(v.neighbors.data() + ahead * n_max, 1);
    __builtin_prefetch(v.count.data() + ahead, 1);
  }
}

// The lanes of (d, id) (among `valid`) that come before (di, ii) by (d^2, id): the lane query's
// rank of a candidate is the count of these over its list.
SHOAL_TARGET_AVX512 inline __mmask8 ranked_ahead(__mmask8 valid, __m512d d, __m256i id, __m512d di, __m256i ii) {
  const __mmask8 lt = _mm512_mask_cmp_pd_mask(valid, d, di, _CMP_LT_OQ);
  const __mmask8 eq = _mm512_mask_cmp_pd_mask(valid, d, di, _CMP_EQ_OQ);
  return lt | (eq & _mm256_mask_cmplt_epi32_mask(valid, id, ii));
}

// A lane query's list too long to rank in lanes: its n_max nearest by TopK into the row, -1 padded.
inline void top_row(const double* sel_d2, const std::int32_t* sel_id, std::size_t a, std::size_t n_max,
                    std::int32_t* row, double* top_d2) {
  TopK top{top_d2, row, n_max};
  for (std::size_t j = 0; j < a; ++j) top.offer(sel_d2[j], sel_id[j]);
  for (std::size_t j = top.k; j < n_max; ++j) row[j] = -1;
}

// One query's accepted candidates in the lane query: the list, compressed in run order, and its
// first 8 also in registers.
struct LaneList {
  __m512d qx, qy;
  __m256i self;
  __m512d reg_d2;
  __m256i reg_id;
  std::size_t a;
  double* sel_d2;
  std::int32_t* sel_id;
};

// The AVX-512 lists of lane_walk (below): start a query's list, scan a window's runs for Q
// queries, finish a query's row.
struct LanesAvx512 {
  using List = LaneList;

  SHOAL_TARGET_AVX512_POPCNT static void start(List& q, double qx, double qy, std::int32_t self) {
    q.qx = _mm512_set1_pd(qx);
    q.qy = _mm512_set1_pd(qy);
    q.self = _mm256_set1_epi32(self);
    q.reg_d2 = _mm512_setzero_pd();
    q.reg_id = _mm256_setzero_si256();
    q.a = 0;
  }

  // Eight entries of a run, `in` the lanes in the run whose cell is in the window: those within the
  // radius (d^2 <= r2) that are not the query join its list.
  SHOAL_TARGET_AVX512_POPCNT static void accept(List& q, __mmask8 in, __m512d x, __m512d y, __m256i id, __m512d vr2) {
    const __m512d dx = _mm512_sub_pd(x, q.qx);
    const __m512d dy = _mm512_sub_pd(y, q.qy);
    const __m512d d2 = _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy));
    const __mmask8 k = _mm512_mask_cmp_pd_mask(in, d2, vr2, _CMP_LE_OQ) & _mm256_mask_cmpneq_epi32_mask(in, id, q.self);
    const __m512d kd2 = _mm512_maskz_compress_pd(k, d2);
    const __m256i kid = _mm256_maskz_compress_epi32(k, id);
    _mm512_storeu_pd(q.sel_d2 + q.a, kd2);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(q.sel_id + q.a), kid);
    const auto pc = static_cast<unsigned>(__builtin_popcount(k));
    if (q.a < 8) {
      // The first 8 accepted are also expanded into registers after the ones before: a list that
      // short is ranked from them, not reloaded from sel_d2 and sel_id, whose compressed stores at
      // any offset a vector load could only read after they retire.
      const auto place = static_cast<__mmask8>(((1u << pc) - 1u) << q.a);  // lanes a .. a + pc - 1 (below 8)
      q.reg_d2 = _mm512_mask_expand_pd(q.reg_d2, place, kd2);
      q.reg_id = _mm256_mask_expand_epi32(q.reg_id, place, kid);
    }
    q.a += pc;
  }

  // The window's runs, 8 entries per step (masked at the run's end), for Q queries that share the
  // window: the loads and the window test once, the distances and lists per query.
  template <int Q>
  SHOAL_TARGET_AVX512_POPCNT static void scan(List (&qs)[2], const CellRun* runs, std::size_t nr, const GridView& g,
                                              double r2) {
    const __m512d vr2 = _mm512_set1_pd(r2);
    const std::int32_t* __restrict eid = g.id.data();
    const double* __restrict ex = g.x.data();
    const double* __restrict ey = g.y.data();
    const std::int32_t* __restrict ecx = g.cx.data();
    const std::int32_t* __restrict ecy = g.cy.data();
    for (std::size_t r = 0; r < nr; ++r) {
      const CellRun run = runs[r];
      const RunCells cells = run_cells(run);
      for (std::int32_t e = run.r0; e < run.r1; e += 8) {
        const __mmask8 m = run_tail(e, run.r1);
        const __m512d x = _mm512_maskz_loadu_pd(m, ex + e);
        const __m512d y = _mm512_maskz_loadu_pd(m, ey + e);
        const __m256i id = _mm256_maskz_loadu_epi32(m, eid + e);
        const __mmask8 in =
            in_run_cells(cells, m, _mm256_maskz_loadu_epi32(m, ecx + e), _mm256_maskz_loadu_epi32(m, ecy + e));
        for (int i = 0; i < Q; ++i) accept(qs[i], in, x, y, id, vr2);
      }
    }
  }

  // The row of a query from its list: ranked by (d^2, id) in lanes (an entry's rank is the number of
  // list entries before it, a permutation since the keys are unique), -1 padded; past kLaneRanked
  // by TopK (top_row). Its count.
  SHOAL_TARGET_AVX512_POPCNT static void finish(const List& q, std::size_t n_max, std::int32_t* row,
                                                std::uint8_t& count, double* top_d2) {
    const std::size_t a = q.a;
    const double* sel_d2 = q.sel_d2;
    const std::int32_t* sel_id = q.sel_id;
    const auto row_mask = static_cast<__mmask8>((1u << n_max) - 1u);
    // The row is built in a register, candidate i's id put in lane rank(i) (ranks past the 8
    // lanes fall off the mask), and stored once under the row's mask: no scalar stores for a
    // vector load to wait on, and no copy loop (which the compiler makes a call to memcpy).
    __m256i ranked = _mm256_set1_epi32(-1);
    if (a <= 8) {
      // Rank i = how many of the list come before candidate i by (d^2, id), from the registers.
      const auto valid = static_cast<__mmask8>((1u << a) - 1u);
      for (std::size_t i = 0; i < a; ++i) {
        const __m512d di = _mm512_maskz_permutexvar_pd(0xff, _mm512_set1_epi64(static_cast<long long>(i)), q.reg_d2);
        const __m256i ii = _mm256_permutexvar_epi32(_mm256_set1_epi32(static_cast<int>(i)), q.reg_id);
        const auto rank = static_cast<unsigned>(__builtin_popcount(ranked_ahead(valid, q.reg_d2, q.reg_id, di, ii)));
        ranked = _mm256_mask_mov_epi32(ranked, static_cast<__mmask8>(1u << rank), ii);
      }
      _mm256_mask_storeu_epi32(row, row_mask, ranked);
    } else if (a <= kLaneRanked) {
      const std::size_t nv = (a + 7) / 8;
      for (std::size_t i = 0; i < a; ++i) {
        const __m512d di = _mm512_set1_pd(sel_d2[i]);
        const __m256i ii = _mm256_set1_epi32(sel_id[i]);
        unsigned rank = 0;
        for (std::size_t w = 0; w < nv; ++w) {
          const std::size_t left = a - 8 * w;
          const auto valid = static_cast<__mmask8>(left >= 8 ? 0xffu : (1u << left) - 1u);
          const __m512d d = _mm512_load_pd(sel_d2 + 8 * w);
          const __m256i id = _mm256_load_si256(reinterpret_cast<const __m256i*>(sel_id + 8 * w));
          rank += static_cast<unsigned>(__builtin_popcount(ranked_ahead(valid, d, id, di, ii)));
        }
        ranked = _mm256_mask_mov_epi32(ranked, static_cast<__mmask8>(1u << rank), ii);  // rank < a <= 32
      }
      _mm256_mask_storeu_epi32(row, row_mask, ranked);
    } else {
      top_row(q.sel_d2, q.sel_id, a, n_max, row, top_d2);
    }
    count = static_cast<std::uint8_t>(a < n_max ? a : n_max);
  }
};

// The lane query for AVX2 (4 lanes of doubles): the same steps as query_range_lanes_avx512, with
// the compress done by a permutation table indexed by the 4-bit accept mask (AVX2 has no compress)
// and the unsigned column test by a sign flip (AVX2 has no unsigned compare).
struct Avx2Compress {
  alignas(32) std::int32_t pd[16][8];  // 32-bit lanes of the accepted doubles, packed first
  alignas(32) std::int32_t id[16][8];  // accepted 32-bit ids, packed first
  constexpr Avx2Compress() : pd{}, id{} {
    for (int m = 0; m < 16; ++m) {
      int o = 0;
      for (int l = 0; l < 4; ++l)
        if (m & (1 << l)) {
          pd[m][2 * o] = 2 * l;
          pd[m][2 * o + 1] = 2 * l + 1;
          id[m][o] = l;
          ++o;
        }
    }
  }
};
constexpr Avx2Compress kAvx2Compress{};

// One query's accepted candidates in the AVX2 lane query: the list, compressed in run order.
struct LaneListAvx2 {
  __m256d qx, qy;
  __m128i self;
  std::size_t a;
  double* sel_d2;
  std::int32_t* sel_id;
};

// The AVX2 lists of lane_walk: LanesAvx512's steps 4 lanes wide.
struct LanesAvx2 {
  using List = LaneListAvx2;

  SHOAL_TARGET_AVX2_POPCNT static void start(List& q, double qx, double qy, std::int32_t self) {
    q.qx = _mm256_set1_pd(qx);
    q.qy = _mm256_set1_pd(qy);
    q.self = _mm_set1_epi32(self);
    q.a = 0;
  }

  // Four entries of a run, `in` the bits of the lanes in the run whose cell is in the window: those
  // within the radius that are not the query join its list.
  SHOAL_TARGET_AVX2_POPCNT static void accept(List& q, int in, __m256d x, __m256d y, __m128i id, __m256d vr2) {
    const __m256d dx = _mm256_sub_pd(x, q.qx);
    const __m256d dy = _mm256_sub_pd(y, q.qy);
    const __m256d d2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
    const int in_r = _mm256_movemask_pd(_mm256_cmp_pd(d2, vr2, _CMP_LE_OQ));
    const int is_self = _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(id, q.self)));
    const int k = in & in_r & ~is_self;
    const __m256i pd = _mm256_load_si256(reinterpret_cast<const __m256i*>(kAvx2Compress.pd[k]));
    const __m256i pi = _mm256_load_si256(reinterpret_cast<const __m256i*>(kAvx2Compress.id[k]));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(q.sel_d2 + q.a),
                        _mm256_permutevar8x32_epi32(_mm256_castpd_si256(d2), pd));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(q.sel_id + q.a),
                     _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(_mm256_castsi128_si256(id), pi)));
    q.a += static_cast<std::size_t>(__builtin_popcount(static_cast<unsigned>(k)));
  }

  // scan with 4 entries per step.
  template <int Q>
  SHOAL_TARGET_AVX2_POPCNT static void scan(List (&qs)[2], const CellRun* runs, std::size_t nr, const GridView& g,
                                            double r2) {
    const __m256d vr2 = _mm256_set1_pd(r2);
    const std::int32_t* __restrict eid = g.id.data();
    const double* __restrict ex = g.x.data();
    const double* __restrict ey = g.y.data();
    const std::int32_t* __restrict ecx = g.cx.data();
    const std::int32_t* __restrict ecy = g.cy.data();
    const __m256i lane64 = _mm256_setr_epi64x(0, 1, 2, 3);
    const __m128i lane32 = _mm_setr_epi32(0, 1, 2, 3);
    const __m128i sign = _mm_set1_epi32(std::numeric_limits<std::int32_t>::min());
    for (std::size_t r = 0; r < nr; ++r) {
      const CellRun run = runs[r];
      const __m128i vrow = _mm_set1_epi32(run.row);
      const __m128i vlo = _mm_set1_epi32(static_cast<std::int32_t>(run.lo));
      // cx - lo <= span (unsigned) as a signed test with both sides' sign bits flipped.
      const __m128i vspan = _mm_xor_si128(_mm_set1_epi32(static_cast<std::int32_t>(run.span)), sign);
      for (std::int32_t e = run.r0; e < run.r1; e += 4) {
        const std::int32_t rem = run.r1 - e;
        const __m256i m64 = _mm256_cmpgt_epi64(_mm256_set1_epi64x(rem), lane64);
        const __m128i m32 = _mm_cmpgt_epi32(_mm_set1_epi32(rem), lane32);
        const __m256d x = _mm256_maskload_pd(ex + e, m64);
        const __m256d y = _mm256_maskload_pd(ey + e, m64);
        const __m128i id = _mm_maskload_epi32(eid + e, m32);
        const __m128i cx = _mm_maskload_epi32(ecx + e, m32);
        const __m128i cy = _mm_maskload_epi32(ecy + e, m32);
        const int on_row = _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(cy, vrow)));
        const __m128i off = _mm_xor_si128(_mm_sub_epi32(cx, vlo), sign);
        const int past = _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpgt_epi32(off, vspan)));
        const int valid = _mm_movemask_ps(_mm_castsi128_ps(m32));
        const int in = valid & on_row & ~past;
        for (int i = 0; i < Q; ++i) accept(qs[i], in, x, y, id, vr2);
      }
    }
  }

  // The row, ranked 4 lanes at a time (or by TopK past kLaneRanked), built in a register as
  // LanesAvx512::finish builds it: candidate i's id blended into lane rank(i).
  SHOAL_TARGET_AVX2_POPCNT static void finish(const List& q, std::size_t n_max, std::int32_t* row, std::uint8_t& count,
                                              double* top_d2) {
    const std::size_t a = q.a;
    const double* sel_d2 = q.sel_d2;
    const std::int32_t* sel_id = q.sel_id;
    if (a <= kLaneRanked) {
      const __m256i lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
      const __m256i row_mask = _mm256_cmpgt_epi32(_mm256_set1_epi32(static_cast<std::int32_t>(n_max)), lanes);
      __m256i ranked = _mm256_set1_epi32(-1);
      const std::size_t nv = (a + 3) / 4;
      for (std::size_t i = 0; i < a; ++i) {
        const __m256d di = _mm256_set1_pd(sel_d2[i]);
        const __m128i ii = _mm_set1_epi32(sel_id[i]);
        unsigned rank = 0;
        for (std::size_t w = 0; w < nv; ++w) {
          const std::size_t left = a - 4 * w;
          const int valid = left >= 4 ? 0xf : (1 << left) - 1;
          const __m256d d = _mm256_load_pd(sel_d2 + 4 * w);
          const __m128i id = _mm_load_si128(reinterpret_cast<const __m128i*>(sel_id + 4 * w));
          const int lt = _mm256_movemask_pd(_mm256_cmp_pd(d, di, _CMP_LT_OQ));
          const int eq = _mm256_movemask_pd(_mm256_cmp_pd(d, di, _CMP_EQ_OQ));
          const int id_lt = _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpgt_epi32(ii, id)));
          rank += static_cast<unsigned>(__builtin_popcount(static_cast<unsigned>((lt | (eq & id_lt)) & valid)));
        }
        const __m256i at = _mm256_cmpeq_epi32(lanes, _mm256_set1_epi32(static_cast<std::int32_t>(rank)));
        ranked = _mm256_blendv_epi8(ranked, _mm256_set1_epi32(sel_id[i]), at);  // rank < a <= 32
      }
      _mm256_maskstore_epi32(row, row_mask, ranked);
    } else {
      top_row(q.sel_d2, q.sel_id, a, n_max, row, top_d2);
    }
    count = static_cast<std::uint8_t>(a < n_max ? a : n_max);
  }
};

// The walk of both lane queries over the sorted entries [begin, end), Lanes the instruction set's
// lists (LanesAvx512, LanesAvx2), inlined into each copy below. A query whose window is wide, or
// whose runs or candidates do not fit, takes query_range. The next query's window is computed
// ahead; when it is this one's (most of a cell's queries share it), both are scanned in one pass
// over the runs: two independent chains of accepts instead of one.
template <class Lanes>
[[gnu::always_inline]] inline void lane_walk(const NeighborParams& p, const GridView& g, const NeighborView& v,
                                             std::size_t begin, std::size_t end) {
  const std::size_t n_max = p.n_max;
  const double radius = p.radius;
  const double r2 = radius * radius;
  alignas(64) double sel_d2[2][kLaneList + 8];
  alignas(64) std::int32_t sel_id[2][kLaneList + 8];
  double top_d2[kMaxNearest];
  typename Lanes::List lists[2];
  for (int i = 0; i < 2; ++i) lists[i].sel_d2 = sel_d2[i], lists[i].sel_id = sel_id[i];
  CellRun runs[kLaneRuns];
  std::size_t nr = 0, total = 0;
  bool runs_ok = false;
  CellWindow held;  // the window whose runs are in runs[0, nr)
  CellWindow w = begin < end ? window_of(g, begin, radius) : CellWindow{};
  for (std::size_t s = begin; s < end;) {
    prefetch_row(g, v, n_max, s, end);
    const bool small = w.cells() <= 64.0;
    if (small && !(w == held)) {
      held = w;
      runs_ok = detail::window_runs(g, w, runs, kLaneRuns, nr, total);
    }
    const CellWindow next = s + 1 < end ? window_of(g, s + 1, radius) : CellWindow{};
    if (!small || !runs_ok || total > kLaneList) {
      query_range(p, g, v, s, s + 1);  // the general query for this one agent
      w = next;
      ++s;
      continue;
    }
    // The rows are indexed by id.
    const auto id0 = static_cast<std::size_t>(g.id[s]);
    Lanes::start(lists[0], g.x[s], g.y[s], g.id[s]);
    if (s + 1 < end && next == w) {
      prefetch_row(g, v, n_max, s + 1, end);
      Lanes::start(lists[1], g.x[s + 1], g.y[s + 1], g.id[s + 1]);
      Lanes::template scan<2>(lists, runs, nr, g, r2);
      const auto id1 = static_cast<std::size_t>(g.id[s + 1]);
      Lanes::finish(lists[0], n_max, v.neighbors.data() + id0 * n_max, v.count[id0], top_d2);
      Lanes::finish(lists[1], n_max, v.neighbors.data() + id1 * n_max, v.count[id1], top_d2);
      w = s + 2 < end ? window_of(g, s + 2, radius) : CellWindow{};
      s += 2;
    } else {
      Lanes::template scan<1>(lists, runs, nr, g, r2);
      Lanes::finish(lists[0], n_max, v.neighbors.data() + id0 * n_max, v.count[id0], top_d2);
      w = next;
      ++s;
    }
  }
}

SHOAL_TARGET_AVX512_POPCNT void query_range_lanes_avx512(const NeighborParams& p, const GridView& g,
                                                         const NeighborView& v, std::size_t begin, std::size_t end) {
  lane_walk<LanesAvx512>(p, g, v, begin, end);
}

SHOAL_TARGET_AVX2_POPCNT void query_range_lanes_avx2(const NeighborParams& p, const GridView& g, const NeighborView& v,
                                                     std::size_t begin, std::size_t end) {
  lane_walk<LanesAvx2>(p, g, v, begin, end);
}

#endif

}  // namespace

void neighbors_range_isa(SimdIsa isa, const NeighborParams& p, const GridView& g, const NeighborView& v,
                         std::size_t begin, std::size_t end) {
  switch (resolve_simd_isa(isa)) {
#if defined(__x86_64__)
    case SimdIsa::kAvx512:
      if (p.n_max >= 1 && p.n_max <= kLaneNearest && p.radius >= 0.0) {
        query_range_lanes_avx512(p, g, v, begin, end);
      } else {
        query_range_avx512(p, g, v, begin, end);
      }
      break;
    case SimdIsa::kAvx2:
      if (p.n_max >= 1 && p.n_max <= kLaneNearest && p.radius >= 0.0) {
        query_range_lanes_avx2(p, g, v, begin, end);
      } else {
        query_range_avx2(p, g, v, begin, end);
      }
      break;
#else
    case SimdIsa::kAvx2:
      query_range_avx2(p, g, v, begin, end);
      break;
#endif
    default:
      query_range_sse2(p, g, v, begin, end);
      break;
  }
}

void neighbors_range_round4_isa(SimdIsa isa, const NeighborParams& p, const GridView& g, const NeighborView& v,
                                std::size_t begin, std::size_t end) {
  switch (resolve_simd_isa(isa)) {
    case SimdIsa::kAvx512:
      query_range_avx512(p, g, v, begin, end);
      break;
    case SimdIsa::kAvx2:
      query_range_avx2(p, g, v, begin, end);
      break;
    default:
      query_range_sse2(p, g, v, begin, end);
      break;
  }
}

void neighbors_range(const NeighborParams& p, const GridView& g, const NeighborView& v, std::size_t begin,
                     std::size_t end) {
  neighbors_range_isa(SimdIsa::kAuto, p, g, v, begin, end);
}

void neighbors(const NeighborParams& p, const GridView& g, const NeighborView& v) {
  const std::size_t n = v.count.size();
  const std::size_t n_max = p.n_max;
  if (n_max > kMaxNearest) {
    // A real capacity problem: the count is one byte. Report it on every agent, write empty rows.
    for_blocks(n, [&](std::size_t, std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) {
        v.count[i] = 0;
        if (!v.flags.empty()) v.flags[i] |= kFlagNeighborOverflow;
      }
    });
    return;
  }
  if (g.size() < n || n_max == 0) {
    // Some agents are not in the grid (inactive, or the grid failed): clear every row first.
    for_blocks(n, [&](std::size_t, std::size_t b, std::size_t e) {
      std::fill(v.neighbors.begin() + static_cast<std::ptrdiff_t>(b * n_max),
                v.neighbors.begin() + static_cast<std::ptrdiff_t>(e * n_max), -1);
      std::fill(v.count.begin() + static_cast<std::ptrdiff_t>(b), v.count.begin() + static_cast<std::ptrdiff_t>(e),
                std::uint8_t{0});
    });
  }
  if (n_max == 0) return;
  for_blocks(g.size(), [&](std::size_t, std::size_t b, std::size_t e) { neighbors_range(p, g, v, b, e); });
}

}  // namespace shoal::kernels
