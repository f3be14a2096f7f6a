#pragma once
// The renderer's shader sources (GLSL ES 3.00, core in GL 4.3 through ARB_ES3_compatibility).
//
// World -> screen: positions arrive relative to the view centre (subtracted in double on the
// CPU, so float keeps millimetres even far from the origin), are scaled to pixels, and mapped to
// NDC with y negated. The negation puts the world's top at NDC y = -1, which is the first row
// glReadPixels returns: frames come back in image order and need no flip before encoding.

namespace shoal::render::shaders {

/// An agent: one instance of a triangle per agent, turned by its heading, in its colour.
inline constexpr const char* kAgentVertex = R"(#version 300 es
layout(location = 0) in vec2 a_local;   // triangle corner, in triangle lengths
layout(location = 1) in vec4 a_agent;   // x, y relative to the view centre (m), cos, sin of theta
layout(location = 2) in vec4 a_color;   // by mode or by value, chosen on the CPU
uniform float u_scale;                  // px per m
uniform vec2 u_half;                    // half the frame size, px
uniform float u_size;                   // triangle length, px
out vec4 v_color;
void main() {
  float c = a_agent.z, s = a_agent.w;
  vec2 corner = u_size * vec2(c * a_local.x - s * a_local.y, s * a_local.x + c * a_local.y);
  vec2 p = a_agent.xy * u_scale + corner;
  gl_Position = vec4(p.x / u_half.x, -p.y / u_half.y, 0.0, 1.0);
  v_color = a_color;
}
)";

/// Lines and triangles at a world position plus an offset in pixels (rings, food, legend).
inline constexpr const char* kShapeVertex = R"(#version 300 es
layout(location = 0) in vec2 a_pos;     // relative to the view centre, m
layout(location = 1) in vec2 a_offset;  // px, y up
layout(location = 2) in vec4 a_color;
uniform float u_scale;
uniform vec2 u_half;
out vec4 v_color;
void main() {
  vec2 p = a_pos * u_scale + a_offset;
  gl_Position = vec4(p.x / u_half.x, -p.y / u_half.y, 0.0, 1.0);
  v_color = a_color;
}
)";

/// Both programs' fragments: the vertex's colour.
inline constexpr const char* kFlatFragment = R"(#version 300 es
precision mediump float;
in vec4 v_color;
out vec4 o_color;
void main() { o_color = v_color; }
)";

}  // namespace shoal::render::shaders
