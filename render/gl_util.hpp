#pragma once
// Small OpenGL ES helpers shared by the drawing pieces: shader programs and error checks.
#include <string>

namespace shoal::render {

/// Compiles and links a GLSL ES 3.00 program; throws RenderError with the info log on failure.
unsigned make_program(const char* vertex_src, const char* fragment_src, const std::string& name);

/// Throws RenderError naming `step` and the GL error if glGetError reports one.
void check_gl(const char* step);

/// Makes a vertex array `vao` over a new buffer `vbo` of interleaved vertices {x, y, u, v}
/// (floats): attribute 0 the position, attribute 1 the texture coordinate; leaves neither bound.
void make_xyuv_vertex_array(unsigned& vao, unsigned& vbo);

/// The symbolic name of a GL error code, e.g. "GL_OUT_OF_MEMORY".
const char* gl_error_name(unsigned code);

}  // namespace shoal::render
