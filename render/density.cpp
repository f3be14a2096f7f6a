#include "render/density.hpp"

#include <GLES3/gl3.h>

#include <algorithm>
#include <cmath>

#include "kernels/density_splat.hpp"
#include "kernels/types.hpp"
#include "render/gl_util.hpp"

namespace shoal::render {

namespace {

// A quad in NDC with its texture coordinates; texture row 0 (the grid's top row) at NDC y = -1,
// which is the image's top row (the renderer's frames come back top row first).
const char* kDensityVertex = R"(#version 300 es
layout(location = 0) in vec2 a_pos;
layout(location = 1) in vec2 a_uv;
out vec2 v_uv;
void main() {
  gl_Position = vec4(a_pos, 0.0, 1.0);
  v_uv = a_uv;
}
)";
const char* kDensityFragment = R"(#version 300 es
precision mediump float;
uniform sampler2D u_tex;
in vec2 v_uv;
out vec4 o_color;
void main() { o_color = texture(u_tex, v_uv); }
)";

// One pass of the [1 2 1] / 4 kernel along x, then along y (edges clamp: mass is kept).
void smooth(std::vector<double>& v, int cols, int rows) {
  std::vector<double> t(v.size());
  auto idx = [cols](int c, int r) {
    return static_cast<std::size_t>(r) * static_cast<std::size_t>(cols) + static_cast<std::size_t>(c);
  };
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      t[idx(c, r)] =
          0.25 * v[idx(std::max(c - 1, 0), r)] + 0.5 * v[idx(c, r)] + 0.25 * v[idx(std::min(c + 1, cols - 1), r)];
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      v[idx(c, r)] =
          0.25 * t[idx(c, std::max(r - 1, 0))] + 0.5 * t[idx(c, r)] + 0.25 * t[idx(c, std::min(r + 1, rows - 1))];
}

}  // namespace

int density_cell_px(double spacing_px) {
  if (!std::isfinite(spacing_px)) return 2;
  return static_cast<int>(std::clamp(std::lround(0.75 * spacing_px), 2L, 16L));
}

DensityGrid density_grid_for(const PixelMap& m, int cell_px) {
  DensityGrid g;
  g.cell_px = std::max(cell_px, 1);
  g.cols = (m.width + g.cell_px - 1) / g.cell_px;
  g.rows = (m.height + g.cell_px - 1) / g.cell_px;
  g.value.assign(static_cast<std::size_t>(g.cols) * static_cast<std::size_t>(g.rows), 0.0);
  return g;
}

std::vector<std::uint64_t> splat_sums(const sim::FrameView& f, const PixelMap& m, const DensityGrid& g) {
  std::vector<std::uint64_t> sums(g.value.size(), 0);
  if (g.cols == 0 || g.rows == 0) return sums;
  const auto captured = static_cast<std::uint8_t>(kernels::Mode::kCaptured);
  const double inv_cell = 1.0 / g.cell_px;
  for (std::size_t i = 0; i < f.x.size(); ++i) {
    if (!f.mode.empty() && f.mode[i] == captured) continue;
    int c0 = 0, r0 = 0;
    double wu = 0, wv = 0;
    if (!kernels::density_splat_at(f.x[i], f.y[i], m.cx, m.cy, m.ppm, 0.5 * m.width, 0.5 * m.height, inv_cell, g.cols,
                                   g.rows, c0, r0, wu, wv))
      continue;  // off screen (or NaN)
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b) {
        const int c = c0 + a, r = r0 + b;
        if (c < 0 || c >= g.cols || r < 0 || r >= g.rows) continue;
        sums[static_cast<std::size_t>(r) * static_cast<std::size_t>(g.cols) + static_cast<std::size_t>(c)] +=
            static_cast<std::uint32_t>(kernels::density_corner_weight(wu, wv, a, b));
      }
  }
  return sums;
}

void finish_density(DensityGrid& g, std::span<const std::uint64_t> sums, const PixelMap& m, double spacing) {
  for (std::size_t k = 0; k < g.value.size(); ++k) g.value[k] = static_cast<double>(sums[k]) / kernels::kDensityOne;
  if (g.cols == 0 || g.rows == 0) return;
  smooth(g.value, g.cols, g.rows);
  smooth(g.value, g.cols, g.rows);
  // Agents per cell -> agents per r^2: a cell is (cell_px / ppm)^2 square metres.
  const double cell_m = g.cell_px / m.ppm;
  const double to_density = spacing * spacing / (cell_m * cell_m);
  for (double& x : g.value) {
    x *= to_density;
    g.max = std::max(g.max, x);
  }
}

DensityGrid splat_density(const sim::FrameView& f, const PixelMap& m, int cell_px, double spacing) {
  DensityGrid g = density_grid_for(m, cell_px);
  finish_density(g, splat_sums(f, m, g), m, spacing);
  return g;
}

Rgba8 density_color(double v) {
  if (!(v >= kDensityFloor)) return {0, 0, 0, 0};
  return ramp_color(v / kDensityTop, false);
}

DensityLayer::DensityLayer() {
  program_ = make_program(kDensityVertex, kDensityFragment, "density");
  u_tex_ = glGetUniformLocation(program_, "u_tex");
  glGenTextures(1, &texture_);
  glBindTexture(GL_TEXTURE_2D, texture_);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  make_xyuv_vertex_array(vao_, vbo_);
  check_gl("creating the density layer");
}

DensityLayer::~DensityLayer() {
  glDeleteBuffers(1, &vbo_);
  glDeleteVertexArrays(1, &vao_);
  glDeleteTextures(1, &texture_);
  glDeleteProgram(program_);
}

void DensityLayer::draw(const DensityGrid& g, int width, int height) {
  if (g.cols == 0 || g.rows == 0) return;
  texels_.resize(g.value.size());
  for (std::size_t k = 0; k < g.value.size(); ++k) texels_[k] = density_color(g.value[k]);
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, texture_);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, g.cols, g.rows, 0, GL_RGBA, GL_UNSIGNED_BYTE, texels_.data());
  // The grid covers cols * cell_px x rows * cell_px pixels from the top-left corner (a little
  // past the right and bottom edges when the frame is not a whole number of cells).
  const float x1 = -1.0f + 2.0f * static_cast<float>(g.cols * g.cell_px) / static_cast<float>(width);
  const float y1 = -1.0f + 2.0f * static_cast<float>(g.rows * g.cell_px) / static_cast<float>(height);
  const float quad[] = {-1, -1, 0, 0, x1, -1, 1, 0, x1, y1, 1, 1, -1, -1, 0, 0, x1, y1, 1, 1, -1, y1, 0, 1};
  glUseProgram(program_);
  glUniform1i(u_tex_, 0);
  glBindVertexArray(vao_);
  glBindBuffer(GL_ARRAY_BUFFER, vbo_);
  glBufferData(GL_ARRAY_BUFFER, sizeof quad, quad, GL_STREAM_DRAW);
  glDrawArrays(GL_TRIANGLES, 0, 6);
  glBindVertexArray(0);
  check_gl("drawing the density field");
}

}  // namespace shoal::render
