#version 430
// kernels::combine_range, one invocation per agent: w_k = sum over N_k of a_lk psi_l in the row's
// (distance, id) order, self last with the remaining weight (4.3)/(4.4), or (4.23).
#include "common.glsl"

layout(local_size_x = LOCAL_SIZE) in;

layout(std430, binding = 0) readonly buffer Rows { int rows[]; };       // n * n_max ids
layout(std430, binding = 1) readonly buffer Counts { uint counts[]; };  // bytes
layout(std430, binding = 2) readonly buffer Active { uint active_bytes[]; };  // bytes
layout(std430, binding = 3) readonly buffer Psi { double psi[]; };      // psi_x, psi_y
layout(std430, binding = 4) buffer Estimate { double est[]; };          // wx, wy (inactive keep theirs)

uniform uint n;
uniform uint stride;
uniform uint n_max;
uniform int metropolis;

// kernels::combination_weight.
double combination_weight(uint count_k, uint count_l) {
  const uint m = (metropolis == 0 || count_k > count_l) ? count_k : count_l;
  precise double a = 1.0lf / double(m + 1u);
  return a;
}

void main() {
  const uint k = item_index();
  if (k >= n) return;
  if (SHOAL_BYTE(active_bytes, 0u, k) == 0u) return;
  const uint ck = SHOAL_BYTE(counts, 0u, k);
  precise double sx = 0.0lf, sy = 0.0lf, wsum = 0.0lf;
  for (uint j = 0u; j < ck; ++j) {
    const uint l = uint(rows[k * n_max + j]);
    precise double a = combination_weight(ck, SHOAL_BYTE(counts, 0u, l));
    sx += a * psi[l];
    sy += a * psi[stride + l];
    wsum += a;
  }
  precise double a_kk = metropolis == 0 ? 1.0lf / double(ck + 1u) : 1.0lf - wsum;
  precise double wx = sx + a_kk * psi[k];
  precise double wy = sy + a_kk * psi[stride + k];
  est[k] = wx;
  est[stride + k] = wy;
}
