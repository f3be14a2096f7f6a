#version 430
// The cameras' summary of the fleet (kernels/fleet_summary.hpp, included: one source with
// sim::summarize) from the device columns, no readback of the state. Pass 0: invocation b sums
// block b (kSummaryBlock agents in id order) into its partial; pass 1: one invocation joins the
// partials in block order into the total after them. The host reads back the total (21 doubles).
#include "common.glsl"
#include "kernels/fleet_summary.hpp"

layout(local_size_x = LOCAL_SIZE) in;

layout(std430, binding = 0) readonly buffer Plant { double plant[]; };  // x, y, theta, cos, sin
layout(std430, binding = 1) readonly buffer Modes { uint mode_bytes[]; };
layout(std430, binding = 2) buffer Parts { double part[]; };  // kFields per block, then the total

uniform uint n;
uniform uint stride;
uniform uint blocks;
uniform int pass_index;
uniform int predator;
uniform double px, py, near2;

const uint kFields = 21u;

void store(uint b, SummaryPart s) {
  const uint o = kFields * b;
  part[o] = s.forage, part[o + 1u] = s.evade, part[o + 2u] = s.captured, part[o + 3u] = s.other;
  part[o + 4u] = s.live_x0, part[o + 5u] = s.live_x1, part[o + 6u] = s.live_y0, part[o + 7u] = s.live_y1;
  part[o + 8u] = s.live_sx, part[o + 9u] = s.live_sy;
  part[o + 10u] = s.all_x0, part[o + 11u] = s.all_x1, part[o + 12u] = s.all_y0, part[o + 13u] = s.all_y1;
  part[o + 14u] = s.all_sx, part[o + 15u] = s.all_sy;
  part[o + 16u] = s.int_x0, part[o + 17u] = s.int_x1, part[o + 18u] = s.int_y0, part[o + 19u] = s.int_y1;
  part[o + 20u] = s.interest;
}

SummaryPart load(uint b) {
  const uint o = kFields * b;
  return SummaryPart(part[o], part[o + 1u], part[o + 2u], part[o + 3u], part[o + 4u], part[o + 5u], part[o + 6u],
                     part[o + 7u], part[o + 8u], part[o + 9u], part[o + 10u], part[o + 11u], part[o + 12u],
                     part[o + 13u], part[o + 14u], part[o + 15u], part[o + 16u], part[o + 17u], part[o + 18u],
                     part[o + 19u], part[o + 20u]);
}

void main() {
  const uint i = item_index();
  SummaryPart s;
  summary_start(s);
  if (pass_index == 0) {
    if (i >= blocks) return;
    const uint end = min(n, (i + 1u) * uint(kSummaryBlock));
    for (uint k = i * uint(kSummaryBlock); k < end; ++k)
      summary_add(s, plant[k], plant[stride + k], int(SHOAL_BYTE(mode_bytes, 0u, k)), predator, px, py, near2);
    store(i, s);
  } else {
    if (i != 0u) return;
    for (uint b = 0u; b < blocks; ++b) summary_join(s, load(b));
    store(blocks, s);
  }
}
