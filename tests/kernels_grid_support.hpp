#pragma once
// Test helpers for the cell list: owned scratch, random layouts. Tests may allocate; kernels do not.
#include <cstdint>
#include <random>
#include <vector>

#include "kernels/grid.hpp"

namespace shoal::test {

/// Owns scratch of the sizes kernels::grid_sizes(n) asks for and builds grids into it.
struct GridBuffers {
  std::vector<std::int32_t> start, id, cx, cy, block_hist, digit_start;
  std::vector<double> x, y;
  std::vector<kernels::SortEntry> order;

  explicit GridBuffers(std::size_t n) {
    const kernels::GridSizes z = kernels::grid_sizes(n);
    start.resize(z.table + 1);
    id.resize(n);
    cx.resize(n);
    cy.resize(n);
    order.resize(n);
    x.resize(n);
    y.resize(n);
    block_hist.resize(z.block_hist);
    digit_start.resize(z.digit_start);
  }
  kernels::GridStorage storage() { return {start, id, x, y, cx, cy, order, block_hist, digit_start}; }
  kernels::GridView build(double cell, const std::vector<double>& px, const std::vector<double>& py,
                          const std::vector<std::uint8_t>& active = {}) {
    return kernels::build_grid({cell}, {px, py, active}, storage());
  }
};

/// n points uniform in [x0, x0 + w) x [y0, y0 + h).
inline void uniform_points(std::mt19937_64& rng, std::size_t n, double x0, double y0, double w, double h,
                           std::vector<double>& x, std::vector<double>& y) {
  std::uniform_real_distribution<double> ux(x0, x0 + w), uy(y0, y0 + h);
  for (std::size_t i = 0; i < n; ++i) {
    x.push_back(ux(rng));
    y.push_back(uy(rng));
  }
}

/// A mix that stresses the grid: a uniform patch at the fleet's density (about 2 agents per 6 m
/// cell), points snapped to cell borders, coincident duplicates, a crowded cell and far strays.
inline void mixed_points(std::uint64_t seed, std::size_t n, std::vector<double>& x, std::vector<double>& y) {
  std::mt19937_64 rng(seed);
  x.clear();
  y.clear();
  const double side = std::sqrt(static_cast<double>(n) * 16.0) + 1.0;
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::uniform_int_distribution<int> kind(0, 19);
  for (std::size_t i = 0; i < n; ++i) {
    double px = -0.5 * side + side * u01(rng), py = -0.5 * side + side * u01(rng);
    switch (kind(rng)) {
      case 0:  // on a cell border (multiples of 6 m) in x, y or both
        px = 6.0 * std::round(px / 6.0);
        break;
      case 1:
        py = 6.0 * std::round(py / 6.0);
        px = 6.0 * std::round(px / 6.0);
        break;
      case 2:  // coincident with an earlier point
        if (i > 0) {
          const auto j = static_cast<std::size_t>(u01(rng) * static_cast<double>(i));
          px = x[j];
          py = y[j];
        }
        break;
      case 3:  // crowded cell
        px = 1.0 + 4.0 * u01(rng);
        py = 1.0 + 4.0 * u01(rng);
        break;
      case 4:  // exactly R = 6 from an earlier point along an axis
        if (i > 0) {
          const auto j = static_cast<std::size_t>(u01(rng) * static_cast<double>(i));
          px = x[j] + 6.0;
          py = y[j];
        }
        break;
      default:
        break;
    }
    if (i % 997 == 5) {  // far strays
      px += (i % 2 ? 1e7 : -1e7);
      py -= 1e7;
    }
    x.push_back(px);
    y.push_back(py);
  }
}

}  // namespace shoal::test
