// The cell mapping of kernels/grid.hpp in GLSL: cell_coord, cell_bucket and the query window pad,
// the same operations as the C++ (the GPU grid and queries then cut the plane exactly as the CPU).
#include "random.glsl"

const int kCellLimit = 1 << 30;
const int kTileSide = 8;

/// kernels::cell_coord: about floor(v * inv_cell), clamped; NaN maps to -kCellLimit.
int cell_coord(double v, double inv_cell) {
  const double kLim = 1073741824.0lf;
  precise double c = v * inv_cell;
  c = (!is_nan(c) && c >= -kLim) ? c : -kLim;
  c = c <= kLim - 1.0lf ? c : kLim - 1.0lf;
  precise double shifted = c + kLim;
  return int(shifted) - kCellLimit;
}

const int kSuperShift = 2;

/// kernels::cell_bucket: Fibonacci hash of the 4 x 4 super tile of 8 x 8 tiles (tables of 2^11
/// buckets and more; single tiles below), then the tile's place in it and the cell's in the tile.
uint cell_bucket(int cx, int cy, int log2_table) {
  const int local = log2_table >= 7 + 2 * kSuperShift ? 2 * kSuperShift : 0;
  const int shift = 3 + (local != 0 ? kSuperShift : 0);
  const uvec2 key = uvec2(uint(cy >> shift), uint(cx >> shift));   // (tx << 32) | ty
  const uvec2 h = mul64(key, uvec2(0x7f4a7c15u, 0x9e3779b9u));     // key * 0x9e3779b97f4a7c15
  const uint hashed = h.y >> uint(32 - (log2_table - 6 - local));  // >> (64 - (log2_table - 6 - local))
  const uint mask = (1u << uint(kSuperShift)) - 1u;
  const uint inner = local != 0 ? ((uint(cy >> 3) & mask) << uint(kSuperShift)) | (uint(cx >> 3) & mask) : 0u;
  const uint slot = (hashed << uint(local)) | inner;
  return (slot << 6) | (uint(cy & 7) << 3) | uint(cx & 7);
}

/// kernels::detail::window_pad.
double window_pad(double q, double radius) {
  precise double p = radius + (abs(q) + radius) * 4e-15lf;
  return p;
}
