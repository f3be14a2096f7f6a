#version 430
// The fp64 conformance probe (gpu/fp64_probe.hpp): one operation per invocation on operands the
// host chose, the result stored as it came out, so the host can compare it bit for bit with its
// own IEEE arithmetic. GLSL asks double division and sqrt for "at least single precision" only
// and lets a compiler fuse a * b + c unless the result is `precise`, so each of those is checked.
#include "common.glsl"

layout(local_size_x = LOCAL_SIZE) in;

layout(std430, binding = 0) readonly buffer Ops { uint op[]; };
layout(std430, binding = 1) readonly buffer Args { double arg[]; };  // a, b, c columns of `stride`
layout(std430, binding = 2) writeonly buffer Results { double result[]; };

uniform uint n;       // cases
uniform uint stride;  // elements per column of arg

// The rounding to an integer of sincos_reduced (kernels/agent_math.hpp) inside a function, as the
// kernels have it: (r c + 1.5 2^52) - 1.5 2^52 with both roundings (no fma, no reassociation).
double rounded_multiple(double r, double c) {
  precise double t = (r * c + kRoundShift) - kRoundShift;
  return t;
}

void main() {
  const uint i = item_index();
  if (i >= n) return;
  const double a = arg[i], b = arg[stride + i], c = arg[2u * stride + i];
  precise double r = 0.0lf;
  switch (op[i]) {
    case 0u: r = a / b; break;
    case 1u: r = sqrt(a); break;
    case 2u: r = a * b + c; break;  // precise: two roundings
    case 3u: r = fma(a, b, c); break;
    case 4u: r = rounded_multiple(a, b); break;
    case 5u: r = (a + b) - b; break;  // precise: no reassociation into a
    case 6u: r = a * b; break;        // subnormal products
    case 7u: r = a + b; break;        // subnormal sums and operands
    case 8u: r = soft_div(a, b); break;
    case 9u: r = soft_sqrt(a); break;
    default: r = 0.0lf; break;
  }
  result[i] = r;
}
