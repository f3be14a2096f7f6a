#include "render/text_overlay.hpp"

#include <GLES3/gl3.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iterator>

#include "render/font_atlas.hpp"
#include "render/gl_util.hpp"
#include "render/render_error.hpp"

namespace shoal::render {

namespace {

// One program for both the box (u_mode 0: flat colour) and the glyphs (u_mode 1: atlas coverage
// as alpha). Pixel coordinates are y-down from the top-left; pixel row 0 maps to NDC y = -1,
// which glReadPixels returns first, so frames come back in image order (see renderer.cpp).
const char* kVertex = R"(#version 300 es
layout(location = 0) in vec2 a_pixel;
layout(location = 1) in vec2 a_uv;
uniform vec2 u_viewport;
out vec2 v_uv;
void main() {
  v_uv = a_uv;
  gl_Position = vec4(a_pixel.x / u_viewport.x * 2.0 - 1.0, a_pixel.y / u_viewport.y * 2.0 - 1.0, 0.0, 1.0);
}
)";
const char* kFragment = R"(#version 300 es
precision mediump float;
in vec2 v_uv;
uniform sampler2D u_atlas;
uniform vec4 u_color;
uniform int u_mode;
out vec4 o_color;
void main() {
  float a = u_mode == 1 ? texture(u_atlas, v_uv).r : 1.0;
  o_color = vec4(u_color.rgb, u_color.a * a);
}
)";

constexpr int kPad = 6;  // px between the box edge and the text

}  // namespace

std::filesystem::path overlay_font_path() {
  const char* env = std::getenv(kFontEnv);
  return env != nullptr && *env != '\0' ? std::filesystem::path(env) : std::filesystem::path(kDefaultFont);
}

TextOverlay::TextOverlay(const std::filesystem::path& font, float pixel_height)
    : pixel_height_(std::clamp(pixel_height, 8.0f, 48.0f)) {
  // Read as a regular file below a size limit and rasterised by FreeType, which validates it:
  // a truncated or foreign file is one clear error, never a crash.
  const std::string hint = std::string("install fonts-dejavu-core or set ") + kFontEnv + " to a TrueType font";
  const std::vector<std::uint8_t> ttf = read_font_file(font, hint);
  FontAtlas baked;
  try {
    baked = bake_font(ttf, pixel_height_, kAtlas, font.string());
  } catch (const RenderError& e) {
    throw RenderError(std::string(e.what()) + " (" + hint + ")");
  }
  glyphs_ = baked.glyphs;
  const std::vector<std::uint8_t>& atlas = baked.pixels;

  glGenTextures(1, &texture_);
  glBindTexture(GL_TEXTURE_2D, texture_);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_R8, kAtlas, kAtlas, 0, GL_RED, GL_UNSIGNED_BYTE, atlas.data());
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  program_ = make_program(kVertex, kFragment, "text overlay");
  u_viewport_ = glGetUniformLocation(program_, "u_viewport");
  u_color_ = glGetUniformLocation(program_, "u_color");
  u_mode_ = glGetUniformLocation(program_, "u_mode");
  make_xyuv_vertex_array(vao_, vbo_);
  check_gl("creating the text overlay");
}

TextOverlay::~TextOverlay() {
  glDeleteBuffers(1, &vbo_);
  glDeleteVertexArrays(1, &vao_);
  glDeleteProgram(program_);
  glDeleteTextures(1, &texture_);
}

PixelRect TextOverlay::measure(const std::vector<std::string>& lines) const {
  float widest = 0;
  for (const std::string& line : lines) {
    float w = 0;
    for (char ch : line) {
      const int c = static_cast<unsigned char>(ch) - FontAtlas::kFirstChar;
      if (c >= 0 && c < FontAtlas::kCharCount) w += glyphs_[static_cast<std::size_t>(c)].xadvance;
    }
    widest = std::max(widest, w);
  }
  const float line_h = std::ceil(pixel_height_ * 1.2f);
  return {0, 0, static_cast<int>(std::ceil(widest)) + 2 * kPad,
          static_cast<int>(line_h * static_cast<float>(lines.size())) + 2 * kPad};
}

int TextOverlay::line_height() const { return static_cast<int>(std::ceil(pixel_height_ * 1.2f)); }

PixelRect TextOverlay::draw(const std::vector<std::string>& lines, int width, int height) {
  FontAtlas layout;  // the glyph boxes only: quad() needs no pixels
  layout.side = kAtlas;
  layout.glyphs = glyphs_;
  const PixelRect box = measure(lines);
  std::vector<float> v;
  auto quad = [&v](float x0, float y0, float x1, float y1, float s0, float t0, float s1, float t1) {
    const float q[] = {x0, y0, s0, t0, x1, y0, s1, t0, x1, y1, s1, t1, x0, y0, s0, t0, x1, y1, s1, t1, x0, y1, s0, t1};
    v.insert(v.end(), std::begin(q), std::end(q));
  };
  quad(static_cast<float>(box.x0), static_cast<float>(box.y0), static_cast<float>(box.x1), static_cast<float>(box.y1),
       0, 0, 0, 0);
  const float line_h = std::ceil(pixel_height_ * 1.2f);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    // stb's y is the baseline; put it about 0.95 em below the line's top.
    float x = kPad, y = kPad + line_h * static_cast<float>(i) + std::round(pixel_height_ * 0.95f);
    for (char ch : lines[i]) {
      GlyphQuad q{};
      if (layout.quad(ch, &x, &y, &q)) quad(q.x0, q.y0, q.x1, q.y1, q.s0, q.t0, q.s1, q.t1);
    }
  }
  glUseProgram(program_);
  glUniform2f(u_viewport_, static_cast<float>(width), static_cast<float>(height));
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, texture_);
  glBindVertexArray(vao_);
  glBindBuffer(GL_ARRAY_BUFFER, vbo_);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(v.size() * sizeof(float)), v.data(), GL_STREAM_DRAW);
  glUniform1i(u_mode_, 0);
  glUniform4f(u_color_, 0.0f, 0.0f, 0.0f, 0.6f);
  glDrawArrays(GL_TRIANGLES, 0, 6);
  glUniform1i(u_mode_, 1);
  glUniform4f(u_color_, 0.92f, 0.92f, 0.92f, 1.0f);
  glDrawArrays(GL_TRIANGLES, 6, static_cast<GLsizei>(v.size() / 4 - 6));
  glBindVertexArray(0);
  return box;
}

}  // namespace shoal::render
