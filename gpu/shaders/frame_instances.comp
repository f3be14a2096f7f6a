#version 430
// The renderer's agent instances straight from the device columns (no readback of the state):
// per agent {float x - cx, float y - cy, float cos theta, float sin theta, RGBA8 by mode}, the
// layout of render/renderer.cpp's AgentInstance (20 bytes), as the CPU path fills it from the
// host columns (cos/sin from sincos_poly, the CPU's std::cos/std::sin: the same floats but
// for a rare last-bit rounding of the double).
#include "common.glsl"

layout(local_size_x = LOCAL_SIZE) in;

layout(std430, binding = 0) readonly buffer Plant { double plant[]; };  // x, y, theta, cos, sin
layout(std430, binding = 1) readonly buffer Modes { uint mode_bytes[]; };
layout(std430, binding = 2) writeonly buffer Instances { uint inst[]; };  // 5 words per agent

uniform uint n;
uniform uint stride;
uniform double cx, cy;
uniform uint color0, color1, color2, color_other;  // RGBA8 (r in the low byte) of modes 0, 1, 2, other

void main() {
  const uint i = item_index();
  if (i >= n) return;
  precise double dx = plant[i] - cx;
  precise double dy = plant[stride + i] - cy;
  double s, c;
  sincos_poly(plant[2u * stride + i], s, c);
  const uint m = SHOAL_BYTE(mode_bytes, 0u, i);
  const uint color = m == 0u ? color0 : m == 1u ? color1 : m == 2u ? color2 : color_other;
  const uint o = 5u * i;
  inst[o] = floatBitsToUint(float(dx));
  inst[o + 1u] = floatBitsToUint(float(dy));
  inst[o + 2u] = floatBitsToUint(float(c));
  inst[o + 3u] = floatBitsToUint(float(s));
  inst[o + 4u] = color;
}
