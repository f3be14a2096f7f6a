#include "render/gl_util.hpp"

#include <GLES3/gl3.h>

#include <string>

#include "render/render_error.hpp"

namespace shoal::render {

const char* gl_error_name(unsigned code) {
  switch (code) {
    case GL_NO_ERROR:
      return "GL_NO_ERROR";
    case GL_INVALID_ENUM:
      return "GL_INVALID_ENUM";
    case GL_INVALID_VALUE:
      return "GL_INVALID_VALUE";
    case GL_INVALID_OPERATION:
      return "GL_INVALID_OPERATION";
    case GL_INVALID_FRAMEBUFFER_OPERATION:
      return "GL_INVALID_FRAMEBUFFER_OPERATION";
    case GL_OUT_OF_MEMORY:
      return "GL_OUT_OF_MEMORY";
    default:
      return "unknown GL error";
  }
}

void make_xyuv_vertex_array(unsigned& vao, unsigned& vbo) {
  glGenVertexArrays(1, &vao);
  glGenBuffers(1, &vbo);
  glBindVertexArray(vao);
  glBindBuffer(GL_ARRAY_BUFFER, vbo);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 4 * sizeof(float), nullptr);
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 2, GL_FLOAT, GL_FALSE, 4 * sizeof(float), reinterpret_cast<void*>(2 * sizeof(float)));
  glBindVertexArray(0);
}

void check_gl(const char* step) {
  const GLenum e = glGetError();
  if (e != GL_NO_ERROR) throw RenderError(std::string("GL: ") + step + " failed (" + gl_error_name(e) + ")");
}

namespace {

// A GL info log as one line, for a one-line error.
std::string one_line(const char* log) {
  std::string line(log);
  for (char& c : line)
    if (c == '\n') c = ' ';
  return line;
}

GLuint compile(GLenum kind, const char* src, const std::string& name) {
  GLuint s = glCreateShader(kind);
  glShaderSource(s, 1, &src, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (ok != GL_TRUE) {
    char log[1024] = {};
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    glDeleteShader(s);
    throw RenderError("GL: compiling the " + std::string(kind == GL_VERTEX_SHADER ? "vertex" : "fragment") +
                      " shader of '" + name + "' failed: " + one_line(log));
  }
  return s;
}

}  // namespace

unsigned make_program(const char* vertex_src, const char* fragment_src, const std::string& name) {
  const GLuint vs = compile(GL_VERTEX_SHADER, vertex_src, name);
  GLuint fs = 0;
  try {
    fs = compile(GL_FRAGMENT_SHADER, fragment_src, name);
  } catch (...) {
    glDeleteShader(vs);
    throw;
  }
  const GLuint prog = glCreateProgram();
  glAttachShader(prog, vs);
  glAttachShader(prog, fs);
  glLinkProgram(prog);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = 0;
  glGetProgramiv(prog, GL_LINK_STATUS, &ok);
  if (ok != GL_TRUE) {
    char log[1024] = {};
    glGetProgramInfoLog(prog, sizeof log, nullptr, log);
    glDeleteProgram(prog);
    throw RenderError("GL: linking the program '" + name + "' failed: " + one_line(log));
  }
  return prog;
}

}  // namespace shoal::render
