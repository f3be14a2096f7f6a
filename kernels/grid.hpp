#pragma once
// Cell list over the fleet, rebuilt each navigation step by a stable counting sort, and the range
// queries the model runs on it (docs/model.md s3 neighbourhoods, s4 reunion search, s5 predator, s9
// metrics).
//
// Layout [choice, ours]: the plane is cut into square cells of side `cell`; cells are grouped in
// 8 x 8 tiles, and a tile is hashed (Fibonacci hashing of its two coordinates) to one of T / 64
// slots of a bucket table of T = bit_ceil(n) >= 128 buckets, bucket = slot * 64 + row * 8 + col.
// From T = 2^11 on, tiles are hashed by 4 x 4 super tiles instead: the super tile picks 16
// consecutive slots and its tiles take them in row-major order, so the tiles beside a tile lie
// one slot (4 KB of entries at the fleet's density) or four slots away, not at a random place: the
// kNN query at 10^6 agents then runs in 63-70 ms instead of 94 (one thread), and the build's
// scatter is as local. Larger super tiles (8 x 8 tiles) lose that at 10^4 to 10^5 agents, where
// too few hashed bits are left and whole super tiles collide.
// Why a hash and not a bounding-box grid: the fleet splits, strays and drifts without bound (an
// agent at (1e7, -1e7) is legal), and a bounding box either allocates by area or, when capped,
// inflates the cells until a dense group falls into one cell and queries go O(N^2). A hash keeps
// memory O(n) and every query O(local density) wherever the agents are. Why tiles: the 3 cells of
// one row of a 3 x 3 window are then consecutive buckets, hence one contiguous run of the sorted
// arrays, so a neighbour query reads about 3 short runs instead of 9 scattered ones. Two cells can
// share a bucket (hash collision); every entry keeps its cell coordinates and queries filter on
// them, so a collision costs a few extra reads, never a wrong or duplicated answer.
//
// Order: entries are sorted by (bucket, agent id). The sort is a stable two-pass counting sort
// (histogram -> exclusive prefix sum -> scatter) on a fixed block partition, so the sorted order is
// a pure function of the positions and the active mask, whatever the thread count.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>

#include "kernels/isa.hpp"
#include "kernels/parallel.hpp"

namespace shoal::kernels {

/// Cell coordinates are clamped to [-kCellLimit, kCellLimit - 1]: beyond about kCellLimit * cell (6.4e9 m
/// for 6 m cells) agents share border cells, which stays correct (clamping is monotone) but slow.
inline constexpr std::int32_t kCellLimit = 1 << 30;

/// Cells per tile side (the tile is kTileSide x kTileSide cells, one contiguous run of buckets).
inline constexpr std::int32_t kTileSide = 8;

/// Smallest bucket table; keeps at least two tile slots.
inline constexpr std::size_t kMinTable = 128;

/// Most bits of the bucket index the first (parallel) sort pass splits on.
inline constexpr int kCoarseBits = 10;

/// Agents per block of the build's first pass, which keeps one coarse-digit histogram per block
/// and sweeps them all serially for the prefix sum: at 2^kCoarseBits digits a histogram per
/// kBlock agents would be 2 bytes an agent (2 MiB at 10^6).
inline constexpr std::size_t kSortBlock = 8 * kBlock;

/// Cell coordinate of a position (m) for cells of side 1 / inv_cell: about floor(v * inv_cell), clamped
/// to [-kCellLimit, kCellLimit - 1]; NaN maps to -kCellLimit. Monotone in v.
inline std::int32_t cell_coord(double v, double inv_cell) {
  constexpr double kLim = static_cast<double>(kCellLimit);
  double c = v * inv_cell;
  // Clamp first so the conversion is defined; NaN fails the first test and lands on the lower
  // border. Truncating c + 2^30 >= 0 is a floor with no branch and no std::floor (which baseline
  // x86-64, lacking SSE4.1 roundsd, expands into a slow sequence). The addition rounds c to
  // 2^-22 cells, so borders may move by that much: harmless, because every query maps points and
  // windows through this same monotone function, and nearest() allows for it in its stop test.
  c = c >= -kLim ? c : -kLim;
  c = c <= kLim - 1.0 ? c : kLim - 1.0;
  return static_cast<std::int32_t>(c + kLim) - kCellLimit;
}

/// Tiles per super-tile side, as a shift: a super tile is 4 x 4 tiles (32 x 32 cells).
inline constexpr int kSuperShift = 2;

/// Bucket of cell (cx, cy) in a table of 2^log2_table buckets (log2_table >= 7).
inline std::uint32_t cell_bucket(std::int32_t cx, std::int32_t cy, int log2_table) {
  // Tables of 2^11 buckets and more hash 4 x 4 super tiles and keep their 16 tiles in row-major
  // order in 16 consecutive slots, so a window crossing into the next tile mostly reads memory a
  // few kilobytes away rather than a random place; smaller tables hash single tiles.
  const int local = log2_table >= 7 + 2 * kSuperShift ? 2 * kSuperShift : 0;
  const int shift = 3 + (local != 0 ? kSuperShift : 0);
  // Arithmetic shift (defined in C++20) keeps negative coordinates on the right (super) tile.
  const auto tx = static_cast<std::uint32_t>(cx >> shift);
  const auto ty = static_cast<std::uint32_t>(cy >> shift);
  const std::uint64_t key = (static_cast<std::uint64_t>(tx) << 32) | ty;
  // Fibonacci hashing: the high bits of key * 2^64/phi depend on every bit of the key.
  const auto hashed = static_cast<std::uint32_t>((key * 0x9e3779b97f4a7c15ull) >> (64 - (log2_table - 6 - local)));
  constexpr std::uint32_t kMask = (1u << kSuperShift) - 1u;
  const std::uint32_t inner = local != 0 ? ((static_cast<std::uint32_t>(cy >> 3) & kMask) << kSuperShift) |
                                               (static_cast<std::uint32_t>(cx >> 3) & kMask)
                                         : 0u;
  const std::uint32_t slot = (hashed << local) | inner;
  return (slot << 6) | (static_cast<std::uint32_t>(cy & 7) << 3) | static_cast<std::uint32_t>(cx & 7);
}

/// Sizes (in elements) of the scratch spans build_grid needs for n points.
struct GridSizes {
  std::size_t table = 0;        ///< buckets T = bit_ceil(n), at least kMinTable
  std::size_t entries = 0;      ///< n: one per point
  std::size_t block_hist = 0;   ///< block_count(n, kSortBlock) * coarse digits
  std::size_t digit_start = 0;  ///< 2 * coarse digits + 1
  int log2_table = 0;           ///< log2(table)
  int coarse_bits = 0;          ///< bits of the first sort pass
  /// Total scratch in bytes for the GridStorage spans at these sizes.
  std::size_t bytes() const;
};

/// Scratch sizes for a grid over n points (n < 2^31).
GridSizes grid_sizes(std::size_t n);

/// Build parameters.
struct GridParams {
  double cell = 6.0;  ///< cell side, m; finite and > 0 (callers pass the communication range R)
};

/// Points to insert; one entry per agent, id = index.
struct GridInput {
  std::span<const double> x, y;          ///< positions, m
  std::span<const std::uint8_t> active;  ///< optional: nonzero = insert; empty = all agents
};

/// A point after the build's first pass (by coarse digit), with what the second pass needs: one
/// record, so that the first pass scatters each point to one place rather than four.
struct SortEntry {
  double x, y;           ///< position, m
  std::int32_t id;       ///< agent id
  std::uint32_t bucket;  ///< cell_bucket of the position
};

/// Caller-owned scratch, at least the sizes grid_sizes(n) gives. The grid view points into it.
struct GridStorage {
  std::span<std::int32_t> start;        ///< table + 1: bucket b holds sorted entries [start[b], start[b+1])
  std::span<std::int32_t> id;           ///< entries: agent id of each sorted entry
  std::span<double> x, y;               ///< entries: position of each sorted entry, m
  std::span<std::int32_t> cx, cy;       ///< entries: cell coordinates of each sorted entry
  std::span<SortEntry> order;           ///< entries: temporary, the points after the first pass
  std::span<std::int32_t> block_hist;   ///< block_hist: temporary, per-block coarse histograms
  std::span<std::int32_t> digit_start;  ///< digit_start: temporary, coarse digit offsets
};

/// A built cell list (read-only). Entries are the active agents sorted by (bucket, id).
struct GridView {
  double cell = 1.0;                     ///< cell side, m
  double inv_cell = 1.0;                 ///< 1 / cell, 1/m
  int log2_table = 7;                    ///< log2 of the number of buckets
  bool ok = false;                       ///< false when the parameters or scratch sizes were invalid (grid is empty)
  std::span<const std::int32_t> start;   ///< buckets + 1 offsets into the entry arrays
  std::span<const std::int32_t> id;      ///< agent id per sorted entry
  std::span<const double> x, y;          ///< position per sorted entry, m
  std::span<const std::int32_t> cx, cy;  ///< cell coordinates per sorted entry
  /// Number of entries (active agents).
  std::size_t size() const { return id.size(); }
};

/// Builds the cell list of the active points into s; O(n), parallel, deterministic. An invalid cell
/// size or too small scratch gives a view with ok == false and no entries.
GridView build_grid(const GridParams& p, const GridInput& in, const GridStorage& s);

/// build_grid with the first pass's buckets computed by one instruction set's copy
/// (kernels/isa.hpp); the same grid bit for bit (tests compare them).
GridView build_grid_isa(SimdIsa isa, const GridParams& p, const GridInput& in, const GridStorage& s);

namespace detail {

/// Half-width (m) of the cell window that surely holds every point whose computed distance to q
/// is <= radius: pads for rounding in q +- r, in the cell mapping and in the distance test.
inline double window_pad(double q, double radius) { return radius + (std::fabs(q) + radius) * 4e-15; }

/// The cells x0 .. x1 by y0 .. y1 of a query window (empty by default).
struct CellWindow {
  std::int64_t x0 = 0, x1 = -1, y0 = 0, y1 = -1;
  bool operator==(const CellWindow&) const = default;
  double cells() const { return static_cast<double>(x1 - x0 + 1) * static_cast<double>(y1 - y0 + 1); }
};

/// The window of cells that surely holds every entry within `radius` of (qx, qy): window_pad's
/// padding through the cell mapping.
inline CellWindow cell_window(const GridView& g, double qx, double qy, double radius) {
  const double px = window_pad(qx, radius), py = window_pad(qy, radius);
  return {cell_coord(qx - px, g.inv_cell), cell_coord(qx + px, g.inv_cell), cell_coord(qy - py, g.inv_cell),
          cell_coord(qy + py, g.inv_cell)};
}

/// The sorted entries [r0, r1) of the buckets of cells lo .. lo + span of cell row `row`: one tile
/// row segment, as scan_row cuts a row. Entries of colliding tiles are included (filter by cell).
struct CellRun {
  std::int32_t r0, r1;
  std::int32_t row;
  std::uint32_t lo, span;
};

/// The non-empty runs of window w in (row, column) order into runs[0, nr), `total` entries in
/// all; false if there are more than max_runs. The entries of the cells that a window two columns
/// on adds are requested first, so that a cell list just built streams in ahead of a walk that
/// moves along its rows (one column ahead gained less).
inline bool window_runs(const GridView& g, const CellWindow& w, CellRun* runs, std::size_t max_runs, std::size_t& nr,
                        std::size_t& total) {
  nr = 0, total = 0;
  for (std::int64_t cy = w.y0; cy <= w.y1; ++cy) {
    const std::int32_t rn =
        g.start[cell_bucket(static_cast<std::int32_t>(w.x1 + 2), static_cast<std::int32_t>(cy), g.log2_table)];
    __builtin_prefetch(g.x.data() + rn);
    __builtin_prefetch(g.y.data() + rn);
    __builtin_prefetch(g.id.data() + rn);
    __builtin_prefetch(g.cx.data() + rn);
    __builtin_prefetch(g.cy.data() + rn);
  }
  for (std::int64_t cy = w.y0; cy <= w.y1; ++cy) {
    const auto row = static_cast<std::int32_t>(cy);
    std::int64_t cc = w.x0;
    while (cc <= w.x1) {
      const std::int64_t tile_end = (cc & ~static_cast<std::int64_t>(kTileSide - 1)) + (kTileSide - 1);
      const std::int64_t ce = tile_end < w.x1 ? tile_end : w.x1;
      const std::uint32_t b0 = cell_bucket(static_cast<std::int32_t>(cc), row, g.log2_table);
      const std::uint32_t b1 = b0 + static_cast<std::uint32_t>(ce - cc);
      const std::int32_t r0 = g.start[b0], r1 = g.start[b1 + 1];
      if (nr == max_runs) return false;
      if (r1 > r0) {
        runs[nr++] = {r0, r1, row, static_cast<std::uint32_t>(cc), static_cast<std::uint32_t>(ce - cc)};
        total += static_cast<std::size_t>(r1 - r0);
      }
      cc = ce + 1;
    }
  }
  return true;
}

/// Calls visit(s) for every sorted entry s whose cell is (cx, cy) with cx in [x0, x1], in (cx, id)
/// order. Consecutive cells of one tile row are consecutive buckets, so each tile is one run.
template <class V>
void scan_row(const GridView& g, std::int64_t cy, std::int64_t x0, std::int64_t x1, V&& visit) {
  const std::int32_t* __restrict start = g.start.data();
  const std::int32_t* __restrict ecx = g.cx.data();
  const std::int32_t* __restrict ecy = g.cy.data();
  const auto row = static_cast<std::int32_t>(cy);
  std::int64_t c = x0;
  while (c <= x1) {
    // The run ends at the tile's last column or at x1.
    const std::int64_t tile_end = (c & ~static_cast<std::int64_t>(kTileSide - 1)) + (kTileSide - 1);
    const std::int64_t e = tile_end < x1 ? tile_end : x1;
    const std::uint32_t b0 = cell_bucket(static_cast<std::int32_t>(c), row, g.log2_table);
    const std::uint32_t b1 = b0 + static_cast<std::uint32_t>(e - c);
    const std::int32_t lo = static_cast<std::int32_t>(c), hi = static_cast<std::int32_t>(e);
    for (std::int32_t s = start[b0], end = start[b1 + 1]; s < end; ++s) {
      // Filter out entries of colliding tiles hashed to the same slot.
      if (ecy[s] == row && ecx[s] >= lo && ecx[s] <= hi) visit(s);
    }
    c = e + 1;
  }
}

}  // namespace detail

/// Calls f(id, dx, dy, d2) for every entry with d2 = dx*dx + dy*dy <= radius^2, where (dx, dy) =
/// (x_id - qx, y_id - qy) in m; the query point itself is not special (filter its id in f if
/// needed). Order is a pure function of the grid and the query: by (cell row, cell column, id) for
/// windows up to about 4 cells per entry, else by sorted entry. Any radius >= 0 (m); NaN visits nothing.
template <class F>
void for_each_within(const GridView& g, double qx, double qy, double radius, F&& f) {
  if (g.size() == 0 || !(radius >= 0.0)) return;
  const double r2 = radius * radius;
  const double* __restrict ex = g.x.data();
  const double* __restrict ey = g.y.data();
  const std::int32_t* __restrict eid = g.id.data();
  auto test = [&](std::int32_t s) {
    const double dx = ex[s] - qx;
    const double dy = ey[s] - qy;
    const double d2 = dx * dx + dy * dy;
    if (d2 <= r2) f(eid[s], dx, dy, d2);
  };
  const detail::CellWindow w = detail::cell_window(g, qx, qy, radius);
  if (w.cells() > 4.0 * static_cast<double>(g.size()) + 64.0) {
    // A window wider than the fleet: scanning every entry once is cheaper than visiting empty cells.
    const auto n = static_cast<std::int32_t>(g.size());
    for (std::int32_t s = 0; s < n; ++s) test(s);
    return;
  }
  for (std::int64_t cy = w.y0; cy <= w.y1; ++cy) detail::scan_row(g, cy, w.x0, w.x1, test);
}

/// Id of the entry nearest to (qx, qy) (m) other than exclude_id, by (squared distance, id); -1 if
/// the grid has no such entry. Searches rings of cells outward, then falls back to a full scan
/// when the rings would cover more cells than n / 16 (so it is O(n) at worst, and far from every
/// entry it costs about two passes over the entries).
std::int32_t nearest(const GridView& g, double qx, double qy, std::int32_t exclude_id = -1);

}  // namespace shoal::kernels
