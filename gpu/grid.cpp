#include "gpu/grid.hpp"

#include <cmath>
#include <string>

#include "gpu/gl_context.hpp"
#include "gpu/gpu_error.hpp"
#include "kernels/types.hpp"

namespace shoal::gpu {

namespace {

std::vector<std::string> defines(std::size_t extra_n_max = 0) {
  std::vector<std::string> d{"LOCAL_SIZE " + std::to_string(GridKernels::kLocalSize)};
  if (extra_n_max > 0) d.push_back("N_MAX " + std::to_string(extra_n_max));
  return d;
}

constexpr std::size_t kScanBlock = 4 * GridKernels::kLocalSize;  // counts per scan work group

std::size_t blocks(std::size_t len) { return (len + kScanBlock - 1) / kScanBlock; }

}  // namespace

void GridBuffers::reshape(std::size_t agents) {
  n = agents;
  const kernels::GridSizes z = kernels::grid_sizes(agents);
  table = z.table;
  log2_table = z.log2_table;
  const std::size_t s = column_stride(agents);
  position.reshape(2, s, 8);
  active.reshape(1, column_stride((agents + 3) / 4), 4);
  start.reshape(1, column_stride(table + 1), 4);
  entry_pos.reshape(2, s, 8);
  entry_int.reshape(3, s, 4);
  bucket_of.reshape(1, s, 4);
  cursor.reshape(1, column_stride(table), 4);
  staged.reshape(1, s, 4);
  std::size_t len = table + 1, level = 0;
  for (; len > 1; len = blocks(len), ++level) {
    if (scan_sums.size() <= level) scan_sums.emplace_back();
    scan_sums[level].reshape(1, column_stride(blocks(len)), 4);
  }
}

std::size_t GridBuffers::bytes() const {
  std::size_t b = position.bytes() + active.bytes() + start.bytes() + entry_pos.bytes() + entry_int.bytes() +
                  bucket_of.bytes() + cursor.bytes() + staged.bytes();
  for (const ColumnBuffer& c : scan_sums) b += c.bytes();
  return b;
}

void NeighborBuffers::reshape(std::size_t agents, std::size_t row_length) {
  n = agents;
  n_max = row_length;
  rows.reshape(1, column_stride(agents * row_length), 4);
  counts.reshape(1, column_stride((agents + 3) / 4), 4);
}

GridKernels::GridKernels(GlContext& ctx)
    : histogram_((ctx.make_current(), "grid_histogram.comp"), defines()),
      scan_("grid_scan.comp", defines()),
      scatter_("grid_scatter.comp", defines()),
      order_("grid_order.comp", defines()),
      nearest_("nearest.comp", defines()) {}

void GridKernels::scan(ColumnBuffer& data, std::size_t len, std::size_t level, GridBuffers& b) {
  // Exclusive scan in place: blocks, then (if more than one) the block totals, then add them back.
  ColumnBuffer& sums = b.scan_sums[level];
  scan_.set("len", static_cast<std::uint32_t>(len));
  scan_.set("mode", std::int32_t{0});
  data.bind(0), sums.bind(1);
  const std::size_t nb = blocks(len);
  scan_.dispatch(nb * kLocalSize, kLocalSize);
  if (nb == 1) return;
  scan(sums, nb, level + 1, b);
  scan_.set("len", static_cast<std::uint32_t>(len));
  scan_.set("mode", std::int32_t{1});
  data.bind(0), sums.bind(1);
  scan_.dispatch(nb * kLocalSize, kLocalSize);
}

void GridKernels::build(double cell, GridBuffers& b, bool masked) {
  b.cell = cell;
  b.inv_cell = 1.0 / cell;
  b.ok = std::isfinite(cell) && cell > 0.0 && std::isfinite(b.inv_cell) &&
         b.n <= static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max());
  b.start.fill32(0, 0u);
  if (!b.ok || b.n == 0) return;  // an empty grid: every start is 0
  b.cursor.fill32(0, 0u);
  histogram_.set("n", static_cast<std::uint32_t>(b.n));
  histogram_.set("stride", static_cast<std::uint32_t>(b.position.stride()));
  histogram_.set("masked", static_cast<std::int32_t>(masked));
  histogram_.set("log2_table", static_cast<std::int32_t>(b.log2_table));
  histogram_.set("inv_cell", b.inv_cell);
  b.position.bind(0), b.active.bind(1), b.bucket_of.bind(2), b.start.bind(3);
  histogram_.dispatch(b.n, kLocalSize);
  scan(b.start, b.table + 1, 0, b);
  scatter_.set("n", static_cast<std::uint32_t>(b.n));
  scatter_.set("reverse", static_cast<std::int32_t>(reverse_staging_));
  b.bucket_of.bind(2), b.start.bind(3), b.cursor.bind(4), b.staged.bind(5);
  scatter_.dispatch(b.n, kLocalSize);
  order_.set("table", static_cast<std::uint32_t>(b.table));
  order_.set("stride", static_cast<std::uint32_t>(b.position.stride()));
  order_.set("entry_stride", static_cast<std::uint32_t>(b.entry_pos.stride()));
  order_.set("inv_cell", b.inv_cell);
  b.position.bind(0), b.bucket_of.bind(2), b.start.bind(3), b.staged.bind(5);
  b.entry_pos.bind(6), b.entry_int.bind(7);
  order_.dispatch(b.n, kLocalSize);
}

const ComputeProgram& GridKernels::knn_program(std::size_t n_max) {
  auto it = knn_.find(n_max);
  if (it == knn_.end()) it = knn_.emplace(n_max, ComputeProgram("knn.comp", defines(n_max))).first;
  return it->second;
}

bool GridKernels::neighbors(const kernels::NeighborParams& p, GridBuffers& b, NeighborBuffers& out) {
  if (p.n_max == 0 || p.n_max > kernels::kMaxNearest || !(p.radius >= 0.0) || !b.ok) return false;
  out.reshape(b.n, p.n_max);
  out.counts.fill32(0, 0u);
  out.rows.fill32(0, 0xffffffffu);  // -1: rows of agents outside the grid (inactive)
  const ComputeProgram& g = knn_program(p.n_max);
  g.set("table", static_cast<std::uint32_t>(b.table));
  g.set("entry_stride", static_cast<std::uint32_t>(b.entry_pos.stride()));
  g.set("log2_table", static_cast<std::int32_t>(b.log2_table));
  g.set("inv_cell", b.inv_cell);
  g.set("radius", p.radius);
  b.start.bind(3), b.entry_pos.bind(6), b.entry_int.bind(7), out.rows.bind(8), out.counts.bind(9);
  g.dispatch(b.n, kLocalSize);
  return true;
}

std::int32_t GridKernels::nearest(const GridBuffers& b, bool masked, double qx, double qy, std::int32_t exclude_id) {
  if (b.n == 0) return -1;
  const std::size_t groups = (b.n + kLocalSize - 1) / kLocalSize;
  partial_d2_.reshape(1, column_stride(groups), 8);
  partial_id_.reshape(1, column_stride(groups), 4);
  nearest_.set("n", static_cast<std::uint32_t>(b.n));
  nearest_.set("stride", static_cast<std::uint32_t>(b.position.stride()));
  nearest_.set("masked", static_cast<std::int32_t>(masked));
  nearest_.set("mode", std::int32_t{0});
  nearest_.set("exclude_id", exclude_id);
  nearest_.set("qx", qx), nearest_.set("qy", qy);
  b.position.bind(0), b.active.bind(1), partial_d2_.bind(2), partial_id_.bind(3);
  nearest_.dispatch(b.n, kLocalSize);
  nearest_.set("n", static_cast<std::uint32_t>(groups));
  nearest_.set("mode", std::int32_t{1});
  nearest_.dispatch(kLocalSize, kLocalSize);
  std::int32_t id = -1;
  partial_id_.download(0, std::span<std::int32_t>(&id, 1));
  return id;
}

void GridKernels::upload(const kernels::GridInput& in) {
  scratch_.reshape(in.x.size());
  scratch_.position.upload(0, in.x), scratch_.position.upload(1, in.y);
  if (!in.active.empty()) scratch_.active.upload_bytes(0, in.active);
}

GridKernels::HostGrid GridKernels::build(const kernels::GridParams& p, const kernels::GridInput& in) {
  upload(in);
  build(p.cell, scratch_, !in.active.empty());
  HostGrid h;
  h.ok = scratch_.ok;
  h.start.resize(scratch_.table + 1);
  scratch_.start.download(0, std::span<std::int32_t>(h.start));
  const auto m = static_cast<std::size_t>(h.start.back());
  h.id.resize(m), h.cx.resize(m), h.cy.resize(m), h.x.resize(m), h.y.resize(m);
  scratch_.entry_int.download(0, std::span<std::int32_t>(h.id));
  scratch_.entry_int.download(1, std::span<std::int32_t>(h.cx));
  scratch_.entry_int.download(2, std::span<std::int32_t>(h.cy));
  scratch_.entry_pos.download(0, std::span<double>(h.x));
  scratch_.entry_pos.download(1, std::span<double>(h.y));
  return h;
}

void GridKernels::neighbors(const kernels::NeighborParams& p, double cell, const kernels::GridInput& in,
                            const kernels::NeighborView& v) {
  upload(in);
  build(cell, scratch_, !in.active.empty());
  const std::size_t n = v.count.size();
  if (!neighbors(p, scratch_, rows_)) {
    // The CPU driver's cases without a query: empty rows; a capacity past one byte is flagged.
    const std::size_t row = p.n_max <= kernels::kMaxNearest ? p.n_max : 0;
    std::fill(v.neighbors.begin(), v.neighbors.begin() + static_cast<std::ptrdiff_t>(n * row), -1);
    std::fill(v.count.begin(), v.count.end(), std::uint8_t{0});
    if (p.n_max > kernels::kMaxNearest && !v.flags.empty())
      for (std::uint8_t& f : v.flags) f |= kernels::kFlagNeighborOverflow;
    return;
  }
  rows_.rows.download(0, v.neighbors.subspan(0, n * p.n_max));
  rows_.counts.download_bytes(0, v.count);
}

std::int32_t GridKernels::nearest(const kernels::GridInput& in, double qx, double qy, std::int32_t exclude_id) {
  upload(in);
  return nearest(scratch_, !in.active.empty(), qx, qy, exclude_id);
}

}  // namespace shoal::gpu
