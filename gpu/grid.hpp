#pragma once
// The cell list and its queries on the GPU: kernels::build_grid (entries sorted by (bucket, id),
// the CPU's layout and hash: histogram -> scan -> staged scatter -> rank by id, no atomic decides
// the final order), kernels::neighbors (N_max nearest by (d2, id)) and kernels::nearest (a
// deterministic argmin, ties by id). Every output is bitwise the CPU kernel's.
#include <cstddef>
#include <cstdint>
#include <map>
#include <span>
#include <vector>

#include "gpu/buffer.hpp"
#include "gpu/shader.hpp"
#include "kernels/grid.hpp"
#include "kernels/neighbors.hpp"

namespace shoal::gpu {

class GlContext;

/// Device columns of a GPU cell list over n agents: the inputs (positions, active bytes), the
/// built grid (start table, entries' x, y and id, cx, cy) and the scratch of the build.
struct GridBuffers {
  std::size_t n = 0;      ///< agents
  std::size_t table = 0;  ///< buckets (kernels::grid_sizes(n).table)
  int log2_table = 0;
  double cell = 1.0, inv_cell = 1.0;       ///< of the last build, m and 1/m
  bool ok = false;                         ///< false when the last build's cell size was invalid (grid empty)
  ColumnBuffer position;                   ///< in: x, y by agent (2 columns)
  ColumnBuffer active;                     ///< in: active bytes (used when masked)
  ColumnBuffer start;                      ///< out: table + 1 offsets
  ColumnBuffer entry_pos;                  ///< out: x, y by entry (2 columns)
  ColumnBuffer entry_int;                  ///< out: id, cx, cy by entry (3 columns)
  ColumnBuffer bucket_of, cursor, staged;  ///< scratch
  std::vector<ColumnBuffer> scan_sums;     ///< scratch: block totals per level of the scan
  /// Shapes every buffer for n agents.
  void reshape(std::size_t agents);
  /// Bytes of device memory held.
  std::size_t bytes() const;
};

/// Neighbour rows on the device: n * n_max ids by agent, and the counts as bytes.
struct NeighborBuffers {
  std::size_t n = 0, n_max = 0;
  ColumnBuffer rows, counts;
  /// Shapes both buffers for n agents and rows of n_max.
  void reshape(std::size_t agents, std::size_t row_length);
  /// Bytes of device memory held.
  std::size_t bytes() const { return rows.bytes() + counts.bytes(); }
};

/// The grid, neighbour and nearest programs. Need a current GlContext for their whole life.
class GridKernels {
 public:
  /// Compiles the grid and nearest programs (the neighbour query compiles per n_max on first use).
  explicit GridKernels(GlContext& ctx);

  /// Builds the cell list of b's uploaded positions (all agents, or the active ones when masked)
  /// for cells of side `cell` (m); an invalid cell leaves an empty grid with b.ok == false, as the
  /// CPU's build_grid does. No readback.
  void build(double cell, GridBuffers& b, bool masked);
  /// Fills out's rows from the grid in b, as kernels::neighbors; returns false (rows untouched)
  /// for the cases the CPU driver handles without a query (n_max == 0 or > kMaxNearest, radius < 0
  /// or NaN, a failed grid), which the caller then handles as the CPU driver does. No readback.
  bool neighbors(const kernels::NeighborParams& p, GridBuffers& b, NeighborBuffers& out);
  /// kernels::nearest over the agents of b (masked as at the last build): the id minimising
  /// (d2, id) other than exclude_id, or -1. Reads one value back (a sync point).
  std::int32_t nearest(const GridBuffers& b, bool masked, double qx, double qy, std::int32_t exclude_id = -1);

  /// Host copies of a built grid, the arrays of a kernels::GridView, for tests.
  struct HostGrid {
    bool ok = false;
    std::vector<std::int32_t> start, id, cx, cy;
    std::vector<double> x, y;
  };
  /// Uploads in, builds, and reads the grid back.
  HostGrid build(const kernels::GridParams& p, const kernels::GridInput& in);
  /// Uploads in, builds, queries and reads the rows back into v (the CPU driver's contract).
  void neighbors(const kernels::NeighborParams& p, double cell, const kernels::GridInput& in,
                 const kernels::NeighborView& v);
  /// Uploads in and runs nearest.
  std::int32_t nearest(const kernels::GridInput& in, double qx, double qy, std::int32_t exclude_id = -1);

  /// Test hook: stage each bucket's agents back to front in the scatter pass. On a driver that
  /// happens to run the atomics in id order (llvmpipe mostly does), this is how a test shows that
  /// the final order comes from the rank pass and not from the atomics.
  void set_reverse_staging(bool on) { reverse_staging_ = on; }

  /// Invocations per work group.
  static constexpr unsigned kLocalSize = 128;

 private:
  bool reverse_staging_ = false;
  void upload(const kernels::GridInput& in);
  void scan(ColumnBuffer& data, std::size_t len, std::size_t level, GridBuffers& b);
  const ComputeProgram& knn_program(std::size_t n_max);
  ComputeProgram histogram_, scan_, scatter_, order_, nearest_;
  std::map<std::size_t, ComputeProgram> knn_;
  ColumnBuffer partial_d2_, partial_id_;
  GridBuffers scratch_;
  NeighborBuffers rows_;
};

}  // namespace shoal::gpu
