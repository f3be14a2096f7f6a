#version 430
// The video's density field from the device columns (render/density.cpp's splat_sums, the same
// integers): each live agent adds its four bilinear weights (kernels/density_splat.hpp, one source
// with the host) to their cells in fixed point, as 64-bit sums kept in two 32-bit words (the low
// word by atomicAdd, a carry into the high word when it wraps). Integer sums: the order the
// invocations add in does not matter. The caller zeroes the sums first.
#include "common.glsl"
#include "kernels/density_splat.hpp"

layout(local_size_x = LOCAL_SIZE) in;

layout(std430, binding = 0) readonly buffer Plant { double plant[]; };  // x, y, theta, cos, sin
layout(std430, binding = 1) readonly buffer Modes { uint mode_bytes[]; };
layout(std430, binding = 2) buffer Sums { uint sums[]; };  // low words (cells), then high words at cells_stride

uniform uint n;
uniform uint stride;
uniform double cx, cy, ppm, half_w, half_h, inv_cell;
uniform int cols, rows;
uniform uint cells_stride;

void main() {
  const uint i = item_index();
  if (i >= n || SHOAL_BYTE(mode_bytes, 0u, i) == 2u) return;  // captured agents are not drawn
  int c0, r0;
  double wu, wv;
  if (density_splat_at(plant[i], plant[stride + i], cx, cy, ppm, half_w, half_h, inv_cell, cols, rows, c0, r0, wu, wv) == 0)
    return;
  for (int a = 0; a < 2; ++a)
    for (int b = 0; b < 2; ++b) {
      const int c = c0 + a, r = r0 + b;
      if (c < 0 || c >= cols || r < 0 || r >= rows) continue;
      const uint q = uint(density_corner_weight(wu, wv, a, b));
      const uint k = uint(r) * uint(cols) + uint(c);
      const uint before = atomicAdd(sums[k], q);
      if (before + q < before) atomicAdd(sums[cells_stride + k], 1u);  // the low word wrapped
    }
}
