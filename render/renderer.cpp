#include "render/renderer.hpp"

#include <GLES3/gl3.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <numbers>

#include "kernels/types.hpp"
#include "render/density.hpp"
#include "render/gl_util.hpp"
#include "render/render_error.hpp"
#include "render/shaders.hpp"
#include "sim/backend.hpp"

namespace shoal::render {

namespace {

// The agent: a dart pointing along +x with its position inside it, near the centroid, so the
// pixel at an agent's position is always the agent's colour.
constexpr float kDart[] = {0.65f, 0.0f, -0.35f, 0.4f, -0.35f, -0.4f};

// One agent as the GPU sees it (20 bytes).
struct AgentInstance {
  float x, y;  // relative to the view centre, m
  float c, s;  // cos, sin of the heading
  Rgba8 color;
};

constexpr int kRingSegments = 128;
constexpr float kRingHalfWidth = 1.25f;  // px
constexpr float kFoodRadius = 7.0f;      // px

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
  o.color_by = p.video.color_by;
  o.draw = p.video.draw;
  o.value_max = color_bar_top(p, o.color_by);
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

  agent_program_ = make_program(shaders::kAgentVertex, shaders::kFlatFragment, "agents");
  ua_scale_ = glGetUniformLocation(agent_program_, "u_scale");
  ua_half_ = glGetUniformLocation(agent_program_, "u_half");
  ua_size_ = glGetUniformLocation(agent_program_, "u_size");
  shape_program_ = make_program(shaders::kShapeVertex, shaders::kFlatFragment, "shapes");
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
  glVertexAttribPointer(2, 4, GL_UNSIGNED_BYTE, GL_TRUE, sizeof(AgentInstance),
                        reinterpret_cast<void*>(offsetof(AgentInstance, color)));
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
  density_layer_.reset();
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
      if (!link_note_)
        std::cerr << "shoal: note: links skipped for " << n << " agents (limit " << kMaxLinkAgents << ")\n";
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
            for (std::size_t q = 0; q < stride; ++q)
              mutual = mutual || f.neighbors[uj * stride + q] == static_cast<std::int32_t>(i);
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
        Rgba8 c = agent_color(f, i);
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
  // A ring of radii ri..ro px about (x, y) as `segments` pairs of triangles: GLES guarantees only
  // 1 px wide lines.
  auto annulus = [&](double x, double y, float ri, float ro, int segments, Rgba8 c) {
    for (int k = 0; k < segments; ++k) {
      const double a0 = kTwoPi * k / segments, a1 = kTwoPi * (k + 1) / segments;
      const auto c0 = static_cast<float>(std::cos(a0)), s0 = static_cast<float>(std::sin(a0));
      const auto c1 = static_cast<float>(std::cos(a1)), s1 = static_cast<float>(std::sin(a1));
      push(x, y, ri * c0, ri * s0, c);
      push(x, y, ro * c0, ro * s0, c);
      push(x, y, ro * c1, ro * s1, c);
      push(x, y, ri * c0, ri * s0, c);
      push(x, y, ro * c1, ro * s1, c);
      push(x, y, ri * c1, ri * s1, c);
    }
  };
  // A captured agent gets a white ring round its grey dart (up to kMaxCaptureRings of them).
  if (f.counts.captured > 0 && f.counts.captured <= kMaxCaptureRings && !f.mode.empty()) {
    const float ri = 0.75f * agent_px_, ro = ri + 1.5f;
    for (std::size_t i = 0; i < f.x.size(); ++i)
      if (f.mode[i] == static_cast<std::uint8_t>(kernels::Mode::kCaptured))
        annulus(f.x[i], f.y[i], ri, ro, 16, {235, 235, 235, 255});
  }
  if (f.has_food) {
    for (int s = 0; s < 48; ++s) {
      const double a0 = kTwoPi * s / 48, a1 = kTwoPi * (s + 1) / 48;
      push(f.food_x, f.food_y, 0, 0, palette::kFood);
      push(f.food_x, f.food_y, kFoodRadius * static_cast<float>(std::cos(a0)),
           kFoodRadius * static_cast<float>(std::sin(a0)), palette::kFood);
      push(f.food_x, f.food_y, kFoodRadius * static_cast<float>(std::cos(a1)),
           kFoodRadius * static_cast<float>(std::sin(a1)), palette::kFood);
    }
  }
  if (f.has_predator) {
    if (f.r_p > 0) {
      // The rings r_p and 2 r_p.
      for (int ring = 1; ring <= 2; ++ring) {
        const float r = static_cast<float>(ring * f.r_p * ppm_);
        annulus(f.predator_x, f.predator_y, std::max(r - kRingHalfWidth, 0.0f), r + kRingHalfWidth, kRingSegments,
                ring == 1 ? palette::kRingInner : palette::kRingOuter);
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

Rgba8 Renderer::agent_color(const sim::FrameView& f, std::size_t i) const {
  return render::agent_color(options_.color_by, options_.value_max, f, i);
}

namespace {

// The largest 1, 2 or 5 x 10^k metres that is at most `max_m`.
double nice_length(double max_m) {
  if (!(max_m > 0)) return 0;
  const double p = std::pow(10.0, std::floor(std::log10(max_m)));
  for (double m : {5.0, 2.0, 1.0})
    if (m * p <= max_m) return m * p;
  return p;
}

std::string metres_text(double m) {
  char buf[32];
  if (m >= 1)
    std::snprintf(buf, sizeof buf, "%g m", m);
  else
    std::snprintf(buf, sizeof buf, "%g cm", m * 100);
  return buf;
}

}  // namespace

// The overlay's lines; fills which line carries a swatch, the colour bar and the scale bar.
std::vector<std::string> Renderer::overlay_lines(const sim::FrameView& f, double bar_metres, bool density) const {
  std::vector<std::string> text;
  if (!options_.title.empty()) text.push_back(options_.title);
  text.push_back(format("t = %.2f s    step %lld", f.t, static_cast<long long>(f.step)));
  // Counts beside their legend swatches; the same names as the plots' legends.
  text.push_back(format("     foraging  %lld", static_cast<long long>(f.counts.forage)));
  text.push_back(format("     evading   %lld", static_cast<long long>(f.counts.evade)));
  // Mode 2: agents a capture took out of the loop (predator.remove_captured). Named "removed", not
  // "captured", so that "removed 0" beside "captures so far 1" reads right when captures are
  // only counted.
  text.push_back(format("     removed   %lld", static_cast<long long>(f.counts.captured)));
  if (f.has_predator) {
    text.push_back("     predator (rings r_p, 2 r_p)");
    text.push_back(format("captures so far  %lld", static_cast<long long>(f.captures)));
  }
  if (f.has_food) text.push_back("     food");
  for (std::string& l : color_legend(options_.color_by, options_.value_max, density)) text.push_back(std::move(l));
  text.emplace_back();  // the scale bar
  text.push_back(metres_text(bar_metres));
  return text;
}

// Swatches, colour bar and scale bar over the overlay box, in pixel coordinates (y down).
void Renderer::build_legend(const std::vector<std::string>& lines, double, double) {
  legend_.clear();
  swatches_.clear();
  const float W = static_cast<float>(options_.width), H = static_cast<float>(options_.height);
  const float lh = static_cast<float>(overlay_->line_height()), pad = static_cast<float>(TextOverlay::padding());
  // A rectangle from pixel (c0, r0) to (c1, r1), y down.
  auto rect = [&](float c0, float r0, float c1, float r1, Rgba8 col) {
    auto v = [&](float c, float r) { legend_.push_back({0, 0, c - 0.5f * W, 0.5f * H - r, col}); };
    v(c0, r0), v(c1, r0), v(c1, r1), v(c0, r0), v(c1, r1), v(c0, r1);
  };
  auto line_row = [&](std::size_t i) { return pad + lh * (static_cast<float>(i) + 0.5f); };
  const float sw = 0.3f * lh, sc = pad + 0.55f * lh;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::string& l = lines[i];
    Rgba8 c{};
    bool swatch = false;
    const bool by_mode = options_.color_by == ColorBy::kMode && !density_on_;
    if (l.rfind("     foraging", 0) == 0)
      swatch = by_mode, c = palette::kForage;
    else if (l.rfind("     evading", 0) == 0)
      swatch = by_mode, c = palette::kEvade;
    else if (l.rfind("     removed", 0) == 0)
      swatch = true, c = palette::kCaptured;
    else if (l.rfind("     predator", 0) == 0)
      swatch = true, c = palette::kPredator;
    else if (l == "     food")
      swatch = true, c = palette::kFood;
    if (swatch) {
      const float r = line_row(i);
      rect(sc - sw, r - sw, sc + sw, r + sw, c);
      swatches_.push_back({static_cast<int>(sc), static_cast<int>(r), c});
    }
  }
  const float right = static_cast<float>(overlay_rect_.x1) - pad;
  // The colour bar sits on the empty line before the last two (value labels, scale bar).
  if (options_.color_by != ColorBy::kMode || density_on_) {
    const bool cyclic = options_.color_by == ColorBy::kHeading && !density_on_;
    const float r = line_row(lines.size() - 4);
    constexpr int kSegments = 48;
    for (int k = 0; k < kSegments; ++k) {
      const float c0 = pad + (right - pad) * static_cast<float>(k) / kSegments;
      const float c1 = pad + (right - pad) * static_cast<float>(k + 1) / kSegments;
      rect(c0, r - 0.3f * lh, c1, r + 0.3f * lh, ramp_color((k + 0.5) / kSegments, cyclic));
    }
    swatches_.push_back({static_cast<int>(pad + 1), static_cast<int>(r), ramp_color(0.5 / kSegments, cyclic)});
    swatches_.push_back({static_cast<int>(right - 2), static_cast<int>(r), ramp_color(1.0 - 0.5 / kSegments, cyclic)});
  }
  // The scale bar: scale_bar_.metres on screen, with end ticks.
  const float r = line_row(lines.size() - 2);
  const float len = static_cast<float>(scale_bar_.metres * ppm_);
  const Rgba8 white{235, 235, 235, 255};
  rect(pad, r - 1.5f, pad + len, r + 1.5f, white);
  rect(pad, r - 0.35f * lh, pad + 2, r + 0.35f * lh, white);
  rect(pad + len - 2, r - 0.35f * lh, pad + len, r + 0.35f * lh, white);
  scale_bar_.row = static_cast<int>(r);
  scale_bar_.col0 = static_cast<int>(pad);
  scale_bar_.col1 = static_cast<int>(pad + len) - 1;
}

// The overlay strip is left of the picture: the camera's view is fitted into the rest of the
// frame, so the overlay never covers an agent the camera frames.
void Renderer::reserve_overlay_strip(const sim::FrameView& f) {
  // The widest of the two legends (points or density): the choice is made after the zoom is known.
  const PixelRect a = overlay_->measure(overlay_lines(f, 1000.0, false));
  const PixelRect d = overlay_->measure(overlay_lines(f, 1000.0, true));
  PixelRect box = a;
  box.x1 = std::max(a.x1, d.x1);
  const double W = options_.width, H = options_.height;
  const double strip = std::min(static_cast<double>(box.x1) + 8.0, 0.6 * W);
  const ViewBounds v = view_;
  const double ppm = std::min((W - strip) / (v.xmax - v.xmin), H / (v.ymax - v.ymin));
  const double centre_col = strip + 0.5 * (W - strip);
  view_.xmin = v.cx() - centre_col / ppm;
  view_.xmax = view_.xmin + W / ppm;
  view_.ymin = v.cy() - 0.5 * H / ppm;
  view_.ymax = view_.ymin + H / ppm;
  ppm_ = ppm;
  strip_px_ = static_cast<int>(std::ceil(strip));
  scale_bar_.metres = nice_length((box.x1 - 2.0 * TextOverlay::padding()) / ppm);
}

// A device frame whose columns this frame needs here: capture rings are drawn at the captured
// agents' positions; over darts or points, trails keep a history (up to kMaxTrailAgents), links
// join neighbours, colours other than by mode read other columns. Darts or points by mode and
// the density field (draw_density) come straight from the device.
bool Renderer::needs_host_columns(const sim::FrameView& f) const {
  const bool rings = f.counts.captured > 0 && f.counts.captured <= kMaxCaptureRings;
  if (density_on_) return rings;
  const bool trails = options_.trails && f.x.size() <= kMaxTrailAgents;
  return rings || trails || options_.links || options_.color_by != ColorBy::kMode;
}

void Renderer::draw(const sim::FrameView& frame) {
  const std::size_t n = frame.x.size();
  if (frame.y.size() != n || frame.theta.size() != n || (!frame.mode.empty() && frame.mode.size() != n))
    throw RenderError("frame columns differ in length (x " + std::to_string(n) + ", y " +
                      std::to_string(frame.y.size()) + ", theta " + std::to_string(frame.theta.size()) + ", mode " +
                      std::to_string(frame.mode.size()) + ")");
  context_.make_current();
  view_ = camera_.view(frame);  // from the frame's summary: a device frame's is the device's
  ppm_ = camera_.pixels_per_metre(view_);
  scale_bar_ = {};
  if (overlay_) reserve_overlay_strip(frame);
  density_on_ = choose_density();
  // The rest draws from f: a device frame's own (its agents from the device), or this instant
  // read back when the frame needs the agents' columns here.
  const bool read_back = frame.device != nullptr && needs_host_columns(frame);
  const sim::FrameNeeds needs{.speeds = options_.color_by == ColorBy::kSpeed,
                              .references = options_.color_by == ColorBy::kTrackingError,
                              .estimates = options_.color_by == ColorBy::kFoodEstimateError ||
                                           options_.color_by == ColorBy::kPredatorEstimateError,
                              .neighbors = options_.links};
  const sim::FrameView host = read_back ? frame.host(needs) : sim::FrameView{};
  const sim::FrameView& f = read_back ? host : frame;
  context_.make_current();
  // Triangle length: 0.35 of the desired spacing r on screen, kept between 6 and 16 px so a
  // small fleet's darts stay visible and a close-up does not show giant darts. Big fleets seen
  // whole go down to 3 px: overlapping 6 px darts merge into one blob, points keep the structure.
  const double min_px = n > 5000 ? 3.0 : 6.0;
  agent_px_ = static_cast<float>(std::clamp(0.35 * options_.spacing * ppm_, min_px, 16.0));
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

  // Nothing of the scene is drawn in the overlay's strip (a fixed camera may frame less than the
  // fleet): the overlay never covers an agent.
  if (overlay_) {
    glEnable(GL_SCISSOR_TEST);
    glScissor(strip_px_, 0, std::max(options_.width - strip_px_, 0), options_.height);
  }
  if (density_on_) {
    trail_frames_ = 0;  // a density field has no trails; they start again with points
    draw_density(f);
  } else {
    update_trails(f);
    build_lines(f, cx, cy);
    draw_shapes(GL_LINES, lines_);
  }
  build_shapes(f, cx, cy);
  draw_shapes(GL_TRIANGLES, shapes_);

  if (n > 0 && !density_on_) {
    glUseProgram(agent_program_);
    glUniform1f(ua_scale_, static_cast<float>(ppm_));
    glUniform2f(ua_half_, 0.5f * static_cast<float>(options_.width), 0.5f * static_cast<float>(options_.height));
    glUniform1f(ua_size_, agent_px_);
    glBindVertexArray(agent_vao_);
    glBindBuffer(GL_ARRAY_BUFFER, agent_instance_vbo_);
    const auto bytes = static_cast<GLsizeiptr>(n * sizeof(AgentInstance));
    if (n > instance_capacity_) {
      instance_capacity_ = n;
      glBufferData(GL_ARRAY_BUFFER, bytes, nullptr, GL_STREAM_DRAW);
    }
    if (f.device != nullptr) {
      // The GPU backend's state buffers fill the instances in this very context: no readback.
      f.device->write_instances(agent_instance_vbo_, cx, cy, packed_mode_colors().data());
      context_.make_current();
      glUseProgram(agent_program_);
      glBindVertexArray(agent_vao_);
      glDrawArraysInstanced(GL_TRIANGLES, 0, 3, static_cast<GLsizei>(n));
    } else {
      // Invalidate-on-map lets the driver hand us fresh memory instead of waiting on last frame's draw.
      auto* dst = static_cast<AgentInstance*>(
          glMapBufferRange(GL_ARRAY_BUFFER, 0, bytes, GL_MAP_WRITE_BIT | GL_MAP_INVALIDATE_BUFFER_BIT));
      if (dst == nullptr) check_gl("glMapBufferRange(agent instances)");
      if (dst == nullptr) throw RenderError("GL: glMapBufferRange(agent instances) returned null");
      const double* __restrict x = f.x.data();
      const double* __restrict y = f.y.data();
      const double* __restrict th = f.theta.data();
      const auto count = static_cast<std::ptrdiff_t>(n);
#pragma omp parallel for schedule(static) if (count > 65536)
      for (std::ptrdiff_t i = 0; i < count; ++i) {
        // cos/sin here, on all cores: llvmpipe runs vertex shaders on one thread.
        dst[i] = {static_cast<float>(x[i] - cx), static_cast<float>(y[i] - cy), static_cast<float>(std::cos(th[i])),
                  static_cast<float>(std::sin(th[i])), agent_color(f, static_cast<std::size_t>(i))};
      }
      glUnmapBuffer(GL_ARRAY_BUFFER);
      glDrawArraysInstanced(GL_TRIANGLES, 0, 3, static_cast<GLsizei>(n));
    }
  }

  if (overlay_) {
    glDisable(GL_SCISSOR_TEST);
    const std::vector<std::string> text = overlay_lines(f, scale_bar_.metres, density_on_);
    overlay_rect_ = overlay_->draw(text, options_.width, options_.height);
    build_legend(text, cx, cy);
    draw_shapes(GL_TRIANGLES, legend_);
  }
  glBindVertexArray(0);

  if (samples_ > 1) {
    glBindFramebuffer(GL_READ_FRAMEBUFFER, msaa_fbo_);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, resolve_fbo_);
    glBlitFramebuffer(0, 0, options_.width, options_.height, 0, 0, options_.width, options_.height, GL_COLOR_BUFFER_BIT,
                      GL_NEAREST);
  }
  glBindFramebuffer(GL_FRAMEBUFFER, resolve_fbo_);
  check_gl("drawing a frame");
}

// video.draw: density or points as asked; auto by how far apart agents at spacing r are on
// screen (density below kDensityEnterPx, points again above kDensityLeavePx).
bool Renderer::choose_density() const {
  switch (options_.draw) {
    case DrawMode::kDensity:
      return true;
    case DrawMode::kPoints:
      return false;
    case DrawMode::kAuto:
      break;
  }
  const double spacing_px = options_.spacing * ppm_;
  return density_on_ ? !(spacing_px > kDensityLeavePx) : spacing_px < kDensityEnterPx;
}

void Renderer::draw_density(const sim::FrameView& f) {
  if (!density_layer_) density_layer_ = std::make_unique<DensityLayer>();
  const PixelMap m{options_.width, options_.height, view_.cx(), view_.cy(), ppm_};
  const int cell_px = density_cell_px(options_.spacing * ppm_);
  if (f.device != nullptr) {
    // The sums from the device columns (the same integers as splat_sums), smoothed here.
    DensityGrid g = density_grid_for(m, cell_px);
    finish_density(
        g, f.device->splat_density(m.cx, m.cy, m.ppm, 0.5 * m.width, 0.5 * m.height, 1.0 / g.cell_px, g.cols, g.rows),
        m, options_.spacing);
    density_grid_ = std::make_unique<DensityGrid>(std::move(g));
  } else {
    density_grid_ = std::make_unique<DensityGrid>(splat_density(f, m, cell_px, options_.spacing));
  }
  density_layer_->draw(*density_grid_, options_.width, options_.height);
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
