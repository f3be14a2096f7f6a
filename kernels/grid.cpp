#include "kernels/grid.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>

#include "kernels/parallel.hpp"

namespace shoal::kernels {

std::size_t GridSizes::bytes() const {
  return (table + 1) * sizeof(std::int32_t) +
         entries * (3 * sizeof(std::int32_t) + 2 * sizeof(double) + sizeof(SortEntry)) +
         block_hist * sizeof(std::int32_t) + digit_start * sizeof(std::int32_t);
}

GridSizes grid_sizes(std::size_t n) {
  GridSizes z;
  // T >= n keeps the mean bucket load <= 1 whatever the spread; the power of two makes the hash a shift.
  z.table = std::max(kMinTable, std::bit_ceil(n));
  z.log2_table = std::countr_zero(z.table);
  z.coarse_bits = std::min(kCoarseBits, z.log2_table);
  z.entries = n;
  z.block_hist = block_count(n, kSortBlock) * (std::size_t{1} << z.coarse_bits);
  z.digit_start = 2 * (std::size_t{1} << z.coarse_bits) + 1;  // offsets, then running cursors
  return z;
}

namespace {

bool storage_fits(const GridSizes& z, const GridStorage& s) {
  const std::size_t n = z.entries;
  return s.start.size() >= z.table + 1 && s.id.size() >= n && s.x.size() >= n && s.y.size() >= n && s.cx.size() >= n &&
         s.cy.size() >= n && s.order.size() >= n && s.block_hist.size() >= z.block_hist &&
         s.digit_start.size() >= z.digit_start;
}

// The bucket of every point in [b, e), in lanes (inactive ones too: the caller skips them), one
// copy per instruction set. Integer and exact double operations only, so every copy gives the
// same buckets as cell_bucket(cell_coord(x), cell_coord(y)) one point at a time.
[[gnu::always_inline]] inline void buckets_of(const double* __restrict px, const double* __restrict py, double inv,
                                              int log2t, std::int32_t* __restrict bucket, std::size_t b,
                                              std::size_t e) {
#pragma omp simd
  for (std::size_t i = b; i < e; ++i) {
    bucket[i] = static_cast<std::int32_t>(cell_bucket(cell_coord(px[i], inv), cell_coord(py[i], inv), log2t));
  }
}

void buckets_sse2(const double* px, const double* py, double inv, int log2t, std::int32_t* bucket, std::size_t b,
                  std::size_t e) {
  buckets_of(px, py, inv, log2t, bucket, b, e);
}

SHOAL_TARGET_AVX2 void buckets_avx2(const double* px, const double* py, double inv, int log2t, std::int32_t* bucket,
                                    std::size_t b, std::size_t e) {
  buckets_of(px, py, inv, log2t, bucket, b, e);
}

SHOAL_TARGET_AVX512 void buckets_avx512(const double* px, const double* py, double inv, int log2t, std::int32_t* bucket,
                                        std::size_t b, std::size_t e) {
  buckets_of(px, py, inv, log2t, bucket, b, e);
}

}  // namespace

GridView build_grid(const GridParams& p, const GridInput& in, const GridStorage& s) {
  return build_grid_isa(SimdIsa::kAuto, p, in, s);
}

GridView build_grid_isa(SimdIsa requested, const GridParams& p, const GridInput& in, const GridStorage& s) {
  const std::size_t n = in.x.size();
  const GridSizes z = grid_sizes(n);
  GridView g;
  g.cell = p.cell;
  g.inv_cell = 1.0 / p.cell;
  g.log2_table = z.log2_table;
  const bool cell_ok = std::isfinite(p.cell) && p.cell > 0.0 && std::isfinite(g.inv_cell);
  if (!cell_ok || in.y.size() != n || (!in.active.empty() && in.active.size() != n) || !storage_fits(z, s) ||
      n > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max())) {
    return g;  // ok == false, no entries
  }

  const double inv = g.inv_cell;
  const int log2t = z.log2_table;
  const std::size_t digits = std::size_t{1} << z.coarse_bits;
  const int shift = log2t - z.coarse_bits;  // bucket >> shift = coarse digit
  const bool masked = !in.active.empty();
  const double* __restrict px = in.x.data();
  const double* __restrict py = in.y.data();
  const std::uint8_t* __restrict act = in.active.data();
  std::int32_t* __restrict hist = s.block_hist.data();
  std::int32_t* __restrict dstart = s.digit_start.data();
  SortEntry* __restrict order = s.order.data();
  const std::size_t nblocks = block_count(n, kSortBlock);
  const SimdIsa isa = resolve_simd_isa(requested);

  {  // The scope of `bucket`, which aliases s.cx (restrict pointers must not meet).
    // Pass 1a: bucket of every agent and a coarse-digit histogram per fixed block. The buckets are
    // kept by id for 1c (the hash costs more than reading them back) in the entry array cx, which is
    // free until pass 2 writes it; buckets are < 2^31, so the int32 holds them exactly.
    std::int32_t* __restrict bucket = s.cx.data();
    for_blocks(n, kSortBlock, [&](std::size_t blk, std::size_t b, std::size_t e) {
      std::int32_t* __restrict h = hist + blk * digits;
      std::fill(h, h + digits, 0);
      switch (isa) {
        case SimdIsa::kAvx512:
          buckets_avx512(px, py, inv, log2t, bucket, b, e);
          break;
        case SimdIsa::kAvx2:
          buckets_avx2(px, py, inv, log2t, bucket, b, e);
          break;
        default:
          buckets_sse2(px, py, inv, log2t, bucket, b, e);
          break;
      }
      // Neighbours in id order mostly share a digit: a run of one digit is counted in a register
      // and added once, not through a load and store of the same counter per agent (each of which
      // waits for the one before).
      std::uint32_t run_digit = 0;
      std::int32_t run = 0;
      for (std::size_t i = b; i < e; ++i) {
        if (masked && act[i] == 0) continue;
        const std::uint32_t d = static_cast<std::uint32_t>(bucket[i]) >> shift;
        if (d != run_digit) {
          h[run_digit] += run;
          run_digit = d;
          run = 0;
        }
        ++run;
      }
      h[run_digit] += run;
    });

    // Pass 1b: exclusive prefix sum in (digit, block) order, so block k's agents of digit d follow
    // those of blocks < k: this is what makes the scatter stable. Both sweeps walk the block rows in
    // memory order (a column walk strides 4 KiB per step and costs a cache miss per value); they are
    // serial but short (about n / 2 additions).
    std::int32_t* __restrict cursor = dstart + digits + 1;  // running cursor per digit
    std::fill(cursor, cursor + digits, 0);
    for (std::size_t blk = 0; blk < nblocks; ++blk) {
      const std::int32_t* __restrict h = hist + blk * digits;
#pragma omp simd
      for (std::size_t d = 0; d < digits; ++d) cursor[d] += h[d];
    }
    dstart[0] = 0;
    for (std::size_t d = 0; d < digits; ++d) {
      dstart[d + 1] = dstart[d] + cursor[d];
      cursor[d] = dstart[d];
    }
    for (std::size_t blk = 0; blk < nblocks; ++blk) {
      std::int32_t* __restrict h = hist + blk * digits;
#pragma omp simd
      for (std::size_t d = 0; d < digits; ++d) {
        const std::int32_t k = h[d];
        h[d] = cursor[d];
        cursor[d] += k;
      }
    }

    // Pass 1c: scatter by coarse digit, within a block in id order, blocks in order. The payload
    // (id, position, bucket: one SortEntry) travels along so that pass 2 reads it contiguously:
    // gathering it by id there would cost a cache miss per value (ids are random within a digit).
    for_blocks(n, kSortBlock, [&](std::size_t blk, std::size_t b, std::size_t e) {
      std::int32_t* __restrict cur = hist + blk * digits;
      // The cursor of the current run of one digit lives in a register, as in 1a.
      std::uint32_t run_digit = 0;
      std::int32_t pos = cur[0];
      for (std::size_t i = b; i < e; ++i) {
        if (masked && act[i] == 0) continue;
        const auto bk = static_cast<std::uint32_t>(bucket[i]);
        const std::uint32_t d = bk >> shift;
        if (d != run_digit) {
          cur[run_digit] = pos;
          run_digit = d;
          pos = cur[d];
        }
        order[pos++] = SortEntry{px[i], py[i], static_cast<std::int32_t>(i), bk};
      }
      cur[run_digit] = pos;
    });
  }

  // Pass 2: each coarse digit owns the buckets [d*F, (d+1)*F) and the entries [dstart[d],
  // dstart[d+1]); a serial counting sort on the low bits finishes it. Digits share nothing, so the
  // result does not depend on the schedule; dynamic balances a crowded digit.
  {
    const std::size_t per_digit = std::size_t{1} << shift;
    const auto nd = static_cast<std::ptrdiff_t>(digits);
    std::int32_t* __restrict start = s.start.data();
    std::int32_t* __restrict eid = s.id.data();
    double* __restrict ex = s.x.data();
    double* __restrict ey = s.y.data();
    std::int32_t* __restrict ecx = s.cx.data();
    std::int32_t* __restrict ecy = s.cy.data();
    // Small fleets stay on one thread: a parallel region would cost more than the sort.
#pragma omp parallel for schedule(dynamic, 16) if (n > kBlock)
    for (std::ptrdiff_t d = 0; d < nd; ++d) {
      const std::size_t base = static_cast<std::size_t>(d) * per_digit;
      const std::int32_t t0 = dstart[d], t1 = dstart[d + 1];
      // start[b + 1] first counts bucket b, then holds its begin and is advanced as the scatter's
      // cursor, ending at the end of b == the begin of b + 1: the final table, start[0] = 0.
      std::int32_t* __restrict cnt = start + base + 1;
      std::fill(cnt, cnt + per_digit, 0);
      for (std::int32_t t = t0; t < t1; ++t) ++cnt[order[t].bucket - base];
      std::int32_t run = t0;
      for (std::size_t j = 0; j < per_digit; ++j) {
        const std::int32_t k = cnt[j];
        cnt[j] = run;
        run += k;
      }
      for (std::int32_t t = t0; t < t1; ++t) {
        const SortEntry o = order[t];
        const std::int32_t pos = cnt[o.bucket - base]++;
        eid[pos] = o.id;
        ex[pos] = o.x;
        ey[pos] = o.y;
        ecx[pos] = cell_coord(o.x, inv);
        ecy[pos] = cell_coord(o.y, inv);
      }
    }
    start[0] = 0;
  }

  const auto m = static_cast<std::size_t>(dstart[digits]);
  g.ok = true;
  g.start = std::span<const std::int32_t>(s.start.data(), z.table + 1);
  g.id = std::span<const std::int32_t>(s.id.data(), m);
  g.x = std::span<const double>(s.x.data(), m);
  g.y = std::span<const double>(s.y.data(), m);
  g.cx = std::span<const std::int32_t>(s.cx.data(), m);
  g.cy = std::span<const std::int32_t>(s.cy.data(), m);
  return g;
}

namespace {

// The lexicographic (d2, id) minimum so far: (inf, INT32_MAX) before any entry.
struct Nearest {
  double d2 = std::numeric_limits<double>::infinity();
  std::int32_t id = std::numeric_limits<std::int32_t>::max();
};

// (d2, id) before (best_d2, best_id): NaN is never before anything.
inline bool nearer(double d2, std::int32_t id, double best_d2, std::int32_t best_id) {
  return (d2 < best_d2) | ((d2 == best_d2) & (id < best_id));
}

// Entries per lane group of the scan: each lane keeps its own minimum, merged at the end.
constexpr std::size_t kScanLanes = 8;
// Entries per block of the scan (a block's minimum is merged under a lock: few blocks, few locks).
constexpr std::size_t kScanBlock = 8 * kBlock;

// The minimum over entries [begin, end) other than exclude_id (NaN distances never win; an
// excluded entry counts as NaN), in one pass: kScanLanes independent minima in a branch-free
// loop, then merged. A minimum under a strict total order, so it does not depend on the order
// the entries are visited in.
Nearest nearest_scan_range(const GridView& g, double qx, double qy, std::int32_t exclude_id, std::size_t begin,
                           std::size_t end) {
  const double* __restrict ex = g.x.data();
  const double* __restrict ey = g.y.data();
  const std::int32_t* __restrict eid = g.id.data();
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  double lane_d2[kScanLanes];
  std::int32_t lane_id[kScanLanes];
  for (std::size_t l = 0; l < kScanLanes; ++l) {
    lane_d2[l] = Nearest{}.d2;
    lane_id[l] = Nearest{}.id;
  }
  std::size_t s = begin;
  for (; s + kScanLanes <= end; s += kScanLanes) {
#pragma omp simd
    for (std::size_t l = 0; l < kScanLanes; ++l) {
      const double dx = ex[s + l] - qx;
      const double dy = ey[s + l] - qy;
      const std::int32_t id = eid[s + l];
      const double d2 = id == exclude_id ? kNaN : dx * dx + dy * dy;
      const bool take = nearer(d2, id, lane_d2[l], lane_id[l]);
      lane_d2[l] = take ? d2 : lane_d2[l];
      lane_id[l] = take ? id : lane_id[l];
    }
  }
  Nearest best;
  for (; s < end; ++s) {
    const double dx = ex[s] - qx;
    const double dy = ey[s] - qy;
    const double d2 = eid[s] == exclude_id ? kNaN : dx * dx + dy * dy;
    if (nearer(d2, eid[s], best.d2, best.id)) best = {d2, eid[s]};
  }
  for (std::size_t l = 0; l < kScanLanes; ++l) {
    if (nearer(lane_d2[l], lane_id[l], best.d2, best.id)) best = {lane_d2[l], lane_id[l]};
  }
  return best;
}

// The lexicographic (d2, id) minimum over every entry other than exclude_id: each block's minimum,
// on the OpenMP team, kept if it comes before the least so far (the same entry whatever the order
// the blocks finish in: the minimum is unique). d2 = inf ties d2 = inf, as in the rings.
Nearest nearest_scan(const GridView& g, double qx, double qy, std::int32_t exclude_id) {
  Nearest best;
  for_blocks(g.size(), kScanBlock, [&](std::size_t, std::size_t b, std::size_t e) {
    const Nearest r = nearest_scan_range(g, qx, qy, exclude_id, b, e);
#pragma omp critical(shoal_nearest_scan)
    if (nearer(r.d2, r.id, best.d2, best.id)) best = r;
  });
  return best;
}

}  // namespace

std::int32_t nearest(const GridView& g, double qx, double qy, std::int32_t exclude_id) {
  const auto n = static_cast<std::int32_t>(g.size());
  if (n == 0) return -1;
  const double* __restrict ex = g.x.data();
  const double* __restrict ey = g.y.data();
  const std::int32_t* __restrict eid = g.id.data();
  Nearest best;
  auto test = [&](std::int32_t s) {
    const std::int32_t id = eid[s];
    if (id == exclude_id) return;
    const double dx = ex[s] - qx;
    const double dy = ey[s] - qy;
    const double d2 = dx * dx + dy * dy;
    // Lexicographic (d2, id), as nearer() but with branches (one or two entries a cell: cheaper
    // than computing both tests): the answer does not depend on the visit order.
    if (d2 < best.d2 || (d2 == best.d2 && id < best.id)) best = {d2, id};
  };
  const auto found = [](const Nearest& m) { return m.id == Nearest{}.id ? std::int32_t{-1} : m.id; };
  const std::int64_t cqx = cell_coord(qx, g.inv_cell), cqy = cell_coord(qy, g.inv_cell);
  // Cell borders are fuzzy: q * inv_cell rounds by ulps of the coordinates and cell_coord rounds
  // to 2^-22 cells; the stop test below leaves a margin for both so a point just across a border
  // is never missed.
  const double qabs = std::fabs(qx) + std::fabs(qy);
  // A ring cell costs a hashed bucket lookup (a cache miss in a large table), about twenty times an
  // entry of the one-pass full scan, and ring k costs about 4.5 k lookups; rings stop once the
  // cells they covered number n / 32, so a query far from every agent (a predator closing in on
  // the fleet from afar) pays under a full scan's time before the scan instead of some forty times
  // it.
  const double budget = static_cast<double>(n) / 32.0 + 64.0;
  const bool finite = std::isfinite(qx) && std::isfinite(qy);
  for (std::int64_t k = 0; finite; ++k) {
    const double side = static_cast<double>(2 * k + 1);
    if (side * side > budget) break;  // rings now cost more than a full scan
    if (k == 0) {
      detail::scan_row(g, cqy, cqx, cqx, test);
    } else {
      detail::scan_row(g, cqy - k, cqx - k, cqx + k, test);
      detail::scan_row(g, cqy + k, cqx - k, cqx + k, test);
      for (std::int64_t cy = cqy - k + 1; cy <= cqy + k - 1; ++cy) {
        detail::scan_row(g, cy, cqx - k, cqx - k, test);
        detail::scan_row(g, cy, cqx + k, cqx + k, test);
      }
    }
    // Every unvisited cell is at least k whole cells away from q's cell, so its points are at a
    // distance >= k * cell (less the margin): a strictly nearer best can no longer change.
    if (found(best) >= 0) {
      const double reach = static_cast<double>(k) * g.cell;
      const double bound = reach - (qabs + reach + g.cell) * 1e-13 - g.cell * 1e-6;
      if (bound > 0.0 && best.d2 < bound * bound) return best.id;
    }
  }
  // Full scan: same lexicographic minimum, so the switch never changes the answer.
  return found(nearest_scan(g, qx, qy, exclude_id));
}

}  // namespace shoal::kernels
