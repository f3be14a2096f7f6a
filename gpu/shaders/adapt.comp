#version 430
// kernels::adapt_range, one invocation per agent: the noisy measurements (4.5)-(4.7) with the
// counter-based normals of (seed, agent, step, stream), and the adapt line of (4.4).
#include "random.glsl"

layout(local_size_x = LOCAL_SIZE) in;

layout(std430, binding = 0) readonly buffer Position { double pos[]; };    // x, y
layout(std430, binding = 1) readonly buffer Estimate { double est[]; };    // wx, wy
layout(std430, binding = 2) readonly buffer Active { uint active_bytes[]; };     // bytes
layout(std430, binding = 3) writeonly buffer Psi { double psi[]; };        // psi_x, psi_y

uniform uint n;
uniform uint stride;
uniform uvec2 seed, step;
uniform uint direction_stream, distance_stream;
uniform double noise_u, noise_d, mu, target_x, target_y;

void main() {
  const uint k = item_index();
  if (k >= n) return;
  const double wx = est[k], wy = est[stride + k];
  if (SHOAL_BYTE(active_bytes, 0u, k) == 0u) {
    psi[k] = wx;
    psi[stride + k] = wy;
    return;
  }
  const double x = pos[k], y = pos[stride + k];
  precise double ex = target_x - x, ey = target_y - y;
  precise double dist = sqrt(ex * ex + ey * ey);
  // (4.6): the unit direction to the target; at the target itself any direction serves.
  precise double ux0 = 1.0lf, uy0 = 0.0lf;
  if (dist > 0.0lf) {
    ux0 = ex / dist;
    uy0 = ey / dist;
  }
  double nu0 = 0.0lf, nu1 = 0.0lf, nd = 0.0lf, unused = 0.0lf;
  const uvec2 prefix = random_prefix(seed, k, step);
  if (noise_u > 0.0lf) normal_pair_from(prefix, direction_stream, nu0, nu1);
  if (noise_d > 0.0lf) normal_pair_from(prefix, distance_stream, nd, unused);
  // (4.7): noisy direction and distance, and the regression d^ = d + u x_k.
  precise double ux = ux0 + noise_u * nu0, uy = uy0 + noise_u * nu1;
  precise double d = (ux0 * ex + uy0 * ey) + noise_d * nd;
  precise double dhat = d + (ux * x + uy * y);
  // (4.4) adapt: psi = w + mu u^T (d^ - u w).
  precise double innovation = dhat - (ux * wx + uy * wy);
  precise double px = wx + mu * ux * innovation;
  precise double py = wy + mu * uy * innovation;
  psi[k] = px;
  psi[stride + k] = py;
}
