#include "render/renderer.hpp"

#include <GLES3/gl3.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <numbers>

#include "kernels/types.hpp"
#include "render/gl_util.hpp"
#include "render/render_error.hpp"

namespace shoal::render {

namespace {

// World -> screen: positions arrive relative to the view centre (subtracted in double on the
// CPU, so float keeps millimetres even far from the origin), are scaled to pixels, and mapped to
// NDC with y negated. The negation puts the world's top at NDC y = -1, which is the first row
// glReadPixels returns: frames come back in image order and need no flip before encoding.
const char* kAgentVertex = R"(#version 300 es
layout(location = 0) in vec2 a_local;   // triangle corner, in triangle lengths
layout(location = 1) in vec4 a_agent;   // x, y relative to the view centre (m), cos, sin of theta
layout(location = 2) in uint a_mode;    // kernels::Mode, clamped to 3
uniform float u_scale;                  // px per m
uniform vec2 u_half;                    // half the frame size, px
uniform float u_size;                   // triangle length, px
uniform vec4 u_colors[4];
out vec4 v_color;
void main() {
  float c = a_agent.z, s = a_agent.w;
  vec2 corner = u_size * vec2(c * a_local.x - s * a_local.y, s * a_local.x + c * a_local.y);
  vec2 p = a_agent.xy * u_scale + corner;
  gl_Position = vec4(p.x / u_half.x, -p.y / u_half.y, 0.0, 1.0);
  v_color = u_colors[a_mode];
}
)";
const char* kShapeVertex = R"(#version 300 es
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
const char* kFlatFragment = R"(#version 300 es
precision mediump float;
in vec4 v_color;
out vec4 o_color;
void main() { o_color = v_color; }
)";

// The agent: a dart pointing along +x with its position inside it, near the centroid, so the
// pixel at an agent's position is always the agent's colour.
constexpr float kDart[] = {0.65f, 0.0f, -0.35f, 0.4f, -0.35f, -0.4f};

// One agent as the GPU sees it (20 bytes).
struct AgentInstance {
  float x, y;   // relative to the view centre, m
  float c, s;   // cos, sin of the heading
  std::uint8_t mode;
  std::uint8_t pad[3];
};

constexpr int kRingSegments = 128;
constexpr float kRingHalfWidth = 1.25f;  // px
constexpr float kFoodRadius = 7.0f;      // px

Rgba8 mode_color(std::uint8_t m) {
  switch (m) {
    case static_cast<std::uint8_t>(kernels::Mode::kForage): return palette::kForage;
    case static_cast<std::uint8_t>(kernels::Mode::kEvade): return palette::kEvade;
    case static_cast<std::uint8_t>(kernels::Mode::kCaptured): return palette::kCaptured;
    default: return palette::kUnknown;
  }
}

void set_color(float* out, Rgba8 c) {
  out[0] = c.r / 255.0f;
  out[1] = c.g / 255.0f;
  out[2] = c.b / 255.0f;
  out[3] = c.a / 255.0f;
}

std::string format(const char* fmt, auto... args) {
  char buf[256];
  std::snprintf(buf, sizeof buf, fmt, args...);
  return buf;
}

}  // namespace

RenderOptions render_options(const sim::SceneParams& p) {
  RenderOptions o;
  o.width = static_cast<int>(p.video.width);
  o.height = static_cast<int>(p.video.height);
  o.msaa = static_cast<int>(p.video.msaa);
  o.trails = p.video.trails;
  o.trail_length = static_cast<int>(p.video.trail_length);
  o.links = p.video.links;
  o.spacing = p.navigation.spacing;
  o.title = p.scene.name;
  return o;
}

Renderer::Renderer(const RenderOptions& options, const sim::SceneParams::Video& camera)
    : options_(options), camera_(camera, options.width, options.height) {
  if (options_.width < 16 || options_.height < 16 || options_.width > 8192 || options_.height > 8192)
    throw RenderError("video size " + std::to_string(options_.width) + "x" + std::to_string(options_.height) +
                      " is outside 16..8192 px");
  GLint max_samples = 0;
  glGetIntegerv(GL_MAX_SAMPLES, &max_samples);
  samples_ = options_.msaa > 1 ? std::min(options_.msaa, static_cast<int>(max_samples)) : 0;

  // The resolved framebuffer is what readback reads; the multisampled one is drawn into and
  // resolved with a blit (multisampled buffers cannot be read directly).
  glGenFramebuffers(1, &resolve_fbo_);
  glGenRenderbuffers(1, &resolve_rb_);
  glBindRenderbuffer(GL_RENDERBUFFER, resolve_rb_);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, options_.width, options_.height);
  glBindFramebuffer(GL_FRAMEBUFFER, resolve_fbo_);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, resolve_rb_);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw RenderError("GL: resolve framebuffer incomplete");
  if (samples_ > 1) {
    glGenFramebuffers(1, &msaa_fbo_);
    glGenRenderbuffers(1, &msaa_rb_);
    glBindRenderbuffer(GL_RENDERBUFFER, msaa_rb_);
    glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples_, GL_RGBA8, options_.width, options_.height);
    glBindFramebuffer(GL_FRAMEBUFFER, msaa_fbo_);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, msaa_rb_);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw RenderError("GL: multisampled framebuffer (" + std::to_string(samples_) + " samples) incomplete");
  }
  check_gl("creating framebuffers");

  agent_program_ = make_program(kAgentVertex, kFlatFragment, "agents");
  ua_scale_ = glGetUniformLocation(agent_program_, "u_scale");
  ua_half_ = glGetUniformLocation(agent_program_, "u_half");
  ua_size_ = glGetUniformLocation(agent_program_, "u_size");
  ua_colors_ = glGetUniformLocation(agent_program_, "u_colors");
  shape_program_ = make_program(kShapeVertex, kFlatFragment, "shapes");
  us_scale_ = glGetUniformLocation(shape_program_, "u_scale");
  us_half_ = glGetUniformLocation(shape_program_, "u_half");

  glGenVertexArrays(1, &agent_vao_);
  glBindVertexArray(agent_vao_);
  glGenBuffers(1, &agent_mesh_vbo_);
  glBindBuffer(GL_ARRAY_BUFFER, agent_mesh_vbo_);
  glBufferData(GL_ARRAY_BUFFER, sizeof kDart, kDart, GL_STATIC_DRAW);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 0, nullptr);
  glGenBuffers(1, &agent_instance_vbo_);
  glBindBuffer(GL_ARRAY_BUFFER, agent_instance_vbo_);
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 4, GL_FLOAT, GL_FALSE, sizeof(AgentInstance), nullptr);
  glVertexAttribDivisor(1, 1);  // one agent per triangle instance
  glEnableVertexAttribArray(2);
  glVertexAttribIPointer(2, 1, GL_UNSIGNED_BYTE, sizeof(AgentInstance),
                         reinterpret_cast<void*>(offsetof(AgentInstance, mode)));
  glVertexAttribDivisor(2, 1);

  glGenVertexArrays(1, &shape_vao_);
  glBindVertexArray(shape_vao_);
  glGenBuffers(1, &shape_vbo_);
  glBindBuffer(GL_ARRAY_BUFFER, shape_vbo_);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, sizeof(ShapeVertex), nullptr);
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 2, GL_FLOAT, GL_FALSE, sizeof(ShapeVertex),
                        reinterpret_cast<void*>(offsetof(ShapeVertex, ox)));
  glEnableVertexAttribArray(2);
  glVertexAttribPointer(2, 4, GL_UNSIGNED_BYTE, GL_TRUE, sizeof(ShapeVertex),
                        reinterpret_cast<void*>(offsetof(ShapeVertex, color)));
  glBindVertexArray(0);
  check_gl("creating vertex buffers");

  if (options_.overlay)
    overlay_ = std::make_unique<TextOverlay>(overlay_font_path(),
                                             std::max(14.0f, static_cast<float>(options_.height) / 40.0f));
}

Renderer::~Renderer() {
  context_.make_current();
  overlay_.reset();
  const GLuint buffers[] = {agent_mesh_vbo_, agent_instance_vbo_, shape_vbo_};
  glDeleteBuffers(3, buffers);
  const GLuint vaos[] = {agent_vao_, shape_vao_};
  glDeleteVertexArrays(2, vaos);
  glDeleteProgram(agent_program_);
  glDeleteProgram(shape_program_);
  const GLuint fbos[] = {msaa_fbo_, resolve_fbo_};
  glDeleteFramebuffers(2, fbos);
  const GLuint rbs[] = {msaa_rb_, resolve_rb_};
  glDeleteRenderbuffers(2, rbs);
}

std::pair<double, double> Renderer::to_pixel(double x, double y) const {
  return {0.5 * options_.width + (x - view_.cx()) * ppm_, 0.5 * options_.height - (y - view_.cy()) * ppm_};
}

void Renderer::update_trails(const sim::FrameView& f) {
  if (!options_.trails) return;
  const std::size_t n = f.x.size();
  const auto length = static_cast<std::size_t>(std::max(options_.trail_length, 2));
  if (n > kMaxTrailAgents) {
    if (!trail_note_)
      std::cerr << "shoal: note: trails skipped for " << n << " agents (limit " << kMaxTrailAgents << ")\n";
    trail_note_ = true;
    trail_frames_ = 0;
    return;
  }
  if (n != trail_agents_) {  // a new fleet (or agents removed): history no longer lines up
    trail_agents_ = n;
    trail_frames_ = 0;
    trail_head_ = 0;
    history_x_.assign(n * length, 0.0);
    history_y_.assign(n * length, 0.0);
  }
  trail_head_ = trail_frames_ == 0 ? 0 : (trail_head_ + 1) % length;
  std::copy(f.x.begin(), f.x.end(), history_x_.begin() + static_cast<std::ptrdiff_t>(trail_head_ * n));
  std::copy(f.y.begin(), f.y.end(), history_y_.begin() + static_cast<std::ptrdiff_t>(trail_head_ * n));
  trail_frames_ = std::min(trail_frames_ + 1, length);
}

void Renderer::build_lines(const sim::FrameView& f, double cx, double cy) {
  lines_.clear();
  const std::size_t n = f.x.size();
  const auto fx = [&](double x) { return static_cast<float>(x - cx); };
  const auto fy = [&](double y) { return static_cast<float>(y - cy); };
  if (options_.links && !f.neighbors.empty() && f.max_neighbors > 0) {
    if (n > kMaxLinkAgents) {
      if (!link_note_) std::cerr << "shoal: note: links skipped for " << n << " agents (limit " << kMaxLinkAgents << ")\n";
      link_note_ = true;
    } else {
      const auto stride = static_cast<std::size_t>(f.max_neighbors);
      for (std::size_t i = 0; i < n; ++i) {
        for (std::size_t k = 0; k < stride; ++k) {
          const std::int32_t j = f.neighbors[i * stride + k];
          if (j < 0 || static_cast<std::size_t>(j) >= n || static_cast<std::size_t>(j) == i) continue;
          const auto uj = static_cast<std::size_t>(j);
          // Draw each pair once: from the lower id, or from i when j does not list i back.
          if (uj < i) {
            bool mutual = false;
            for (std::size_t q = 0; q < stride; ++q) mutual = mutual || f.neighbors[uj * stride + q] == static_cast<std::int32_t>(i);
            if (mutual) continue;
          }
          lines_.push_back({fx(f.x[i]), fy(f.y[i]), 0, 0, palette::kLink});
          lines_.push_back({fx(f.x[uj]), fy(f.y[uj]), 0, 0, palette::kLink});
        }
      }
    }
  }
  if (options_.trails && trail_frames_ >= 2) {
    const std::size_t length = history_x_.size() / std::max<std::size_t>(trail_agents_, 1);
    for (std::size_t age = 0; age + 1 < trail_frames_; ++age) {
      const std::size_t a = (trail_head_ + length - age) % length, b = (trail_head_ + length - age - 1) % length;
      // Fade linearly from 60 % opacity at the agent to nothing at trail_length frames back.
      const float alpha = 0.6f * (1.0f - static_cast<float>(age) / static_cast<float>(length - 1));
      for (std::size_t i = 0; i < trail_agents_; ++i) {
        Rgba8 c = mode_color(f.mode.empty() ? 0 : f.mode[i]);
        c.a = static_cast<std::uint8_t>(std::lround(255.0f * alpha));
        lines_.push_back({fx(history_x_[a * trail_agents_ + i]), fy(history_y_[a * trail_agents_ + i]), 0, 0, c});
        lines_.push_back({fx(history_x_[b * trail_agents_ + i]), fy(history_y_[b * trail_agents_ + i]), 0, 0, c});
      }
    }
  }
}

void Renderer::build_shapes(const sim::FrameView& f, double cx, double cy) {
  shapes_.clear();
  auto push = [&](double x, double y, float ox, float oy, Rgba8 c) {
    shapes_.push_back({static_cast<float>(x - cx), static_cast<float>(y - cy), ox, oy, c});
  };
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  if (f.has_food) {
    for (int s = 0; s < 48; ++s) {
      const double a0 = kTwoPi * s / 48, a1 = kTwoPi * (s + 1) / 48;
      push(f.food_x, f.food_y, 0, 0, palette::kFood);
      push(f.food_x, f.food_y, kFoodRadius * static_cast<float>(std::cos(a0)), kFoodRadius * static_cast<float>(std::sin(a0)), palette::kFood);
      push(f.food_x, f.food_y, kFoodRadius * static_cast<float>(std::cos(a1)), kFoodRadius * static_cast<float>(std::sin(a1)), palette::kFood);
    }
  }
  if (f.has_predator) {
    if (f.r_p > 0) {
      // Rings as thin annuli of triangles: GLES guarantees only 1 px wide lines.
      for (int ring = 1; ring <= 2; ++ring) {
        const float r = static_cast<float>(ring * f.r_p * ppm_);
        const Rgba8 c = ring == 1 ? palette::kRingInner : palette::kRingOuter;
        for (int s = 0; s < kRingSegments; ++s) {
          const double a0 = kTwoPi * s / kRingSegments, a1 = kTwoPi * (s + 1) / kRingSegments;
          const auto c0 = static_cast<float>(std::cos(a0)), s0 = static_cast<float>(std::sin(a0));
          const auto c1 = static_cast<float>(std::cos(a1)), s1 = static_cast<float>(std::sin(a1));
          const float ri = std::max(r - kRingHalfWidth, 0.0f), ro = r + kRingHalfWidth;
          push(f.predator_x, f.predator_y, ri * c0, ri * s0, c);
          push(f.predator_x, f.predator_y, ro * c0, ro * s0, c);
          push(f.predator_x, f.predator_y, ro * c1, ro * s1, c);
          push(f.predator_x, f.predator_y, ri * c0, ri * s0, c);
          push(f.predator_x, f.predator_y, ro * c1, ro * s1, c);
          push(f.predator_x, f.predator_y, ri * c1, ri * s1, c);
        }
      }
    }
    const float size = std::max(2.0f * agent_px_, 14.0f);
    const auto c = static_cast<float>(std::cos(f.predator_theta)), s = static_cast<float>(std::sin(f.predator_theta));
    for (int k = 0; k < 3; ++k) {
      const float lx = kDart[2 * k] * size, ly = kDart[2 * k + 1] * size;
      push(f.predator_x, f.predator_y, c * lx - s * ly, s * lx + c * ly, palette::kPredator);
    }
  }
}

void Renderer::draw_shapes(unsigned mode, const std::vector<ShapeVertex>& v) {
  if (v.empty()) return;
  glUseProgram(shape_program_);
  glUniform1f(us_scale_, static_cast<float>(ppm_));
  glUniform2f(us_half_, 0.5f * static_cast<float>(options_.width), 0.5f * static_cast<float>(options_.height));
  glBindVertexArray(shape_vao_);
  glBindBuffer(GL_ARRAY_BUFFER, shape_vbo_);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(v.size() * sizeof(ShapeVertex)), v.data(), GL_STREAM_DRAW);
  glDrawArrays(mode, 0, static_cast<GLsizei>(v.size()));
}

void Renderer::draw(const sim::FrameView& f) {
  const std::size_t n = f.x.size();
  if (f.y.size() != n || f.theta.size() != n || (!f.mode.empty() && f.mode.size() != n))
    throw RenderError("frame columns differ in length (x " + std::to_string(n) + ", y " + std::to_string(f.y.size()) +
                      ", theta " + std::to_string(f.theta.size()) + ", mode " + std::to_string(f.mode.size()) + ")");
  context_.make_current();
  view_ = camera_.view(f);
  ppm_ = camera_.pixels_per_metre(view_);
  // Triangle length: 0.35 of the desired spacing r on screen, kept between 6 and 16 px so a
  // million-agent field still shows every agent and a close-up does not show giant darts.
  agent_px_ = static_cast<float>(std::clamp(0.35 * options_.spacing * ppm_, 6.0, 16.0));
  const double cx = view_.cx(), cy = view_.cy();

  glBindFramebuffer(GL_FRAMEBUFFER, samples_ > 1 ? msaa_fbo_ : resolve_fbo_);
  glViewport(0, 0, options_.width, options_.height);
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_CULL_FACE);  // the y flip reverses winding; nothing here is one-sided anyway
  glClearColor(palette::kBackground.r / 255.0f, palette::kBackground.g / 255.0f, palette::kBackground.b / 255.0f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT);
  glEnable(GL_BLEND);
  // Colour blends by alpha; destination alpha stays 1 so frames are opaque.
  glBlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);

  update_trails(f);
  build_lines(f, cx, cy);
  draw_shapes(GL_LINES, lines_);
  build_shapes(f, cx, cy);
  draw_shapes(GL_TRIANGLES, shapes_);

  if (n > 0) {
    glUseProgram(agent_program_);
    glUniform1f(ua_scale_, static_cast<float>(ppm_));
    glUniform2f(ua_half_, 0.5f * static_cast<float>(options_.width), 0.5f * static_cast<float>(options_.height));
    glUniform1f(ua_size_, agent_px_);
    float colors[16];
    set_color(colors + 0, palette::kForage);
    set_color(colors + 4, palette::kEvade);
    set_color(colors + 8, palette::kCaptured);
    set_color(colors + 12, palette::kUnknown);
    glUniform4fv(ua_colors_, 4, colors);
    glBindVertexArray(agent_vao_);
    glBindBuffer(GL_ARRAY_BUFFER, agent_instance_vbo_);
    const auto bytes = static_cast<GLsizeiptr>(n * sizeof(AgentInstance));
    if (n > instance_capacity_) {
      instance_capacity_ = n;
      glBufferData(GL_ARRAY_BUFFER, bytes, nullptr, GL_STREAM_DRAW);
    }
    // Invalidate-on-map lets the driver hand us fresh memory instead of waiting on last frame's draw.
    auto* dst = static_cast<AgentInstance*>(
        glMapBufferRange(GL_ARRAY_BUFFER, 0, bytes, GL_MAP_WRITE_BIT | GL_MAP_INVALIDATE_BUFFER_BIT));
    if (dst == nullptr) check_gl("glMapBufferRange(agent instances)");
    if (dst == nullptr) throw RenderError("GL: glMapBufferRange(agent instances) returned null");
    const double* __restrict x = f.x.data();
    const double* __restrict y = f.y.data();
    const double* __restrict th = f.theta.data();
    const std::uint8_t* mode = f.mode.empty() ? nullptr : f.mode.data();
    const auto count = static_cast<std::ptrdiff_t>(n);
#pragma omp parallel for schedule(static) if (count > 65536)
    for (std::ptrdiff_t i = 0; i < count; ++i) {
      // cos/sin here, on all cores: llvmpipe runs vertex shaders on one thread.
      dst[i] = {static_cast<float>(x[i] - cx), static_cast<float>(y[i] - cy), static_cast<float>(std::cos(th[i])),
                static_cast<float>(std::sin(th[i])), mode != nullptr ? std::min<std::uint8_t>(mode[i], 3) : std::uint8_t{0},
                {0, 0, 0}};
    }
    glUnmapBuffer(GL_ARRAY_BUFFER);
    glDrawArraysInstanced(GL_TRIANGLES, 0, 3, static_cast<GLsizei>(n));
  }

  if (overlay_) {
    std::vector<std::string> text;
    if (!options_.title.empty()) text.push_back(options_.title);
    text.push_back(format("t = %.2f s    step %lld", f.t, static_cast<long long>(f.step)));
    text.push_back(format("forage %lld   evade %lld   captured %lld   captures %lld",
                          static_cast<long long>(f.counts.forage), static_cast<long long>(f.counts.evade),
                          static_cast<long long>(f.counts.captured), static_cast<long long>(f.captures)));
    overlay_rect_ = overlay_->draw(text, options_.width, options_.height);
  }
  glBindVertexArray(0);

  if (samples_ > 1) {
    glBindFramebuffer(GL_READ_FRAMEBUFFER, msaa_fbo_);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, resolve_fbo_);
    glBlitFramebuffer(0, 0, options_.width, options_.height, 0, 0, options_.width, options_.height,
                      GL_COLOR_BUFFER_BIT, GL_NEAREST);
  }
  glBindFramebuffer(GL_FRAMEBUFFER, resolve_fbo_);
  check_gl("drawing a frame");
}

void Renderer::read_pixels(std::vector<std::uint8_t>& rgba) {
  context_.make_current();
  rgba.resize(static_cast<std::size_t>(options_.width) * static_cast<std::size_t>(options_.height) * 4);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, resolve_fbo_);
  glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, options_.width, options_.height, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data());
  check_gl("glReadPixels");
}

}  // namespace shoal::render
