#pragma once
// Small OpenGL ES helpers shared by the drawing pieces: shader programs and error checks.
#include <string>

namespace shoal::render {

/// Compiles and links a GLSL ES 3.00 program; throws RenderError with the info log on failure.
unsigned make_program(const char* vertex_src, const char* fragment_src, const std::string& name);

/// Throws RenderError naming `step` and the GL error if glGetError reports one.
void check_gl(const char* step);

/// The symbolic name of a GL error code, e.g. "GL_OUT_OF_MEMORY".
const char* gl_error_name(unsigned code);

}  // namespace shoal::render
