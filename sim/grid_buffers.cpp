#include "sim/grid_buffers.hpp"

namespace shoal::sim {

GridBuffers::GridBuffers(std::size_t n) { resize(n); }

void GridBuffers::resize(std::size_t n) {
  sizes_ = kernels::grid_sizes(n);
  start_.assign(sizes_.table + 1, 0);
  for (Column<std::int32_t>* c : {&id_, &cx_, &cy_}) c->assign(sizes_.entries, 0);
  for (Column<double>* c : {&x_, &y_}) c->assign(sizes_.entries, 0.0);
  order_.assign(sizes_.entries, kernels::SortEntry{});
  block_hist_.assign(sizes_.block_hist, 0);
  digit_start_.assign(sizes_.digit_start, 0);
}

kernels::GridView GridBuffers::build(double cell, std::span<const double> x, std::span<const double> y,
                                     std::span<const std::uint8_t> active) {
  const kernels::GridStorage s{start_, id_, x_, y_, cx_, cy_, order_, block_hist_, digit_start_};
  return kernels::build_grid({cell}, {x, y, active}, s);
}

}  // namespace shoal::sim
