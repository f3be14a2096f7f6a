#version 430
// The predator's captures (sim::capture_agents): the capture rule of kernels/capture_agent.hpp,
// the file the CPU includes, for every agent of this step's cell list (the active ones), with
// d2 = dx*dx + dy*dy and d = x - q as kernels::for_each_within computes it. An invocation owns
// one word of the byte columns, four agents' caught marks and modes, so it reads and writes them
// with no atomics; only the count of new captures is an atomicAdd (order-free).
#include "common.glsl"
#include "kernels/capture_agent.hpp"

layout(local_size_x = LOCAL_SIZE) in;

layout(std430, binding = 0) readonly buffer Plant { double plant[]; };  // x, y, ...
layout(std430, binding = 1) readonly buffer Active { uint active_bytes[]; };  // bytes of this step
layout(std430, binding = 2) buffer Caught { uint caught[]; };           // bytes
layout(std430, binding = 3) buffer Modes { uint modes[]; };             // bytes
layout(std430, binding = 4) buffer Count { uint new_captures; };

uniform uint n;
uniform uint stride;
uniform double qx, qy;
uniform double r2;  // radius * radius
uniform int remove_captured;

void main() {
  const uint w = item_index();
  if (w >= (n + 3u) / 4u) return;
  const uint in_list = active_bytes[w];
  uint c_word = caught[w], m_word = modes[w];
  int fresh = 0;
  for (uint b = 0u; b < 4u; ++b) {
    const uint i = 4u * w + b, sh = 8u * b;
    if (i >= n || ((in_list >> sh) & 0xffu) == 0u) continue;
    precise double dx = plant[i] - qx;
    precise double dy = plant[stride + i] - qy;
    precise double d2 = dx * dx + dy * dy;
    int c = int((c_word >> sh) & 0xffu), m = int((m_word >> sh) & 0xffu);
    fresh += capture_agent(d2, r2, remove_captured, c, m);
    c_word = (c_word & ~(0xffu << sh)) | (uint(c) << sh);
    m_word = (m_word & ~(0xffu << sh)) | (uint(m) << sh);
  }
  caught[w] = c_word;
  modes[w] = m_word;
  if (fresh > 0) atomicAdd(new_captures, uint(fresh));
}
