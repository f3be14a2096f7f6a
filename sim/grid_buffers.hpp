#pragma once
// Owned scratch for the cell list (kernels/grid.hpp), sized once per fleet and rebuilt in place.
#include <cstddef>
#include <cstdint>
#include <span>

#include "kernels/grid.hpp"
#include "sim/column.hpp"

namespace shoal::sim {

/// The storage a GridView points into.
class GridBuffers {
 public:
  /// Sizes the buffers for n points.
  explicit GridBuffers(std::size_t n);
  /// Re-sizes the buffers for n points in place (their memory is reused where it suffices).
  void resize(std::size_t n);
  /// Builds the cell list of the active points with cells of side `cell` (m).
  kernels::GridView build(double cell, std::span<const double> x, std::span<const double> y,
                          std::span<const std::uint8_t> active);
  /// Bytes held.
  std::size_t bytes() const { return sizes_.bytes(); }

 private:
  kernels::GridSizes sizes_;
  Column<std::int32_t> start_, id_, cx_, cy_, block_hist_, digit_start_;
  Column<double> x_, y_;
  Column<kernels::SortEntry> order_;
};

}  // namespace shoal::sim
