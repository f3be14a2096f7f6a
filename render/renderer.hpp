#pragma once
// Draws one frame of a run from the SoA columns into an offscreen framebuffer: agents as
// instanced oriented triangles coloured by mode, the predator with its r_p and 2 r_p rings, the
// food, optional fading trails and neighbour links, and a text overlay. The colours are
// render/colors.hpp, the shaders render/shaders.hpp.
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "render/camera.hpp"
#include "render/colors.hpp"
#include "render/egl_context.hpp"
#include "render/text_overlay.hpp"
#include "scene/scene.hpp"
#include "sim/frame.hpp"

namespace shoal::render {

/// Trails are kept only up to this many agents (their history costs trail_length x 16 bytes each).
inline constexpr std::size_t kMaxTrailAgents = 50000;
/// Captured agents are ringed only up to this many of them.
inline constexpr std::int64_t kMaxCaptureRings = 10000;
/// Neighbour links are drawn only up to this many agents.
inline constexpr std::size_t kMaxLinkAgents = 200000;

/// How agents are drawn (video.draw).
using sim::DrawMode;

class DensityLayer;
struct DensityGrid;

/// What to draw; from SceneParams::Video, with the overlay switchable for tests.
struct RenderOptions {
  int width = 1280, height = 720;     ///< frame size, px (even, for yuv420p)
  int msaa = 4;                       ///< samples per pixel; 0 or 1 = no multisampling
  bool trails = true;                 ///< fading trails of the last trail_length frames
  int trail_length = 40;              ///< frames
  bool links = false;                 ///< lines to each agent's neighbours
  bool overlay = true;                ///< time, counts, legend or colour bar, scale bar (left of the agents)
  ColorBy color_by = ColorBy::kMode;  ///< agent colouring
  DrawMode draw = DrawMode::kAuto;    ///< darts/points, density field, or by zoom
  double value_max = 1;               ///< top of the colour bar: m/s (speed), m (tracking and estimate errors)
  double spacing = 4.0;               ///< desired inter-agent distance r, m (sets the triangle size)
  std::string title;                  ///< first overlay line (the scene's name)
};

/// RenderOptions from a scene: video.* keys, navigation.spacing, scene.name.
RenderOptions render_options(const sim::SceneParams& p);

/// Owns a headless context and draws frames into a single-sample RGBA8 framebuffer whose first
/// row in memory (glReadPixels order) is the image's top row.
class Renderer {
 public:
  /// Creates the EGL context, framebuffers and shaders; throws RenderError.
  Renderer(const RenderOptions& options, const sim::SceneParams::Video& camera);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Draws `f` and leaves the resolved image in framebuffer(). Also advances the trails.
  void draw(const sim::FrameView& f);
  /// Reads the last frame synchronously into `rgba` (width*height*4 bytes, top row first).
  void read_pixels(std::vector<std::uint8_t>& rgba);
  /// The resolved single-sample framebuffer object to read back from.
  unsigned framebuffer() const { return resolve_fbo_; }
  /// Frame width, px.
  int width() const { return options_.width; }
  /// Frame height, px.
  int height() const { return options_.height; }
  /// The view of the last frame drawn, m.
  const ViewBounds& view() const { return view_; }
  /// Where world point (x, y) m fell in the last frame: (column, row) px, row 0 at the top.
  std::pair<double, double> to_pixel(double x, double y) const;
  /// The overlay's box in the last frame (empty when the overlay is off).
  const PixelRect& overlay_rect() const { return overlay_rect_; }
  /// The scale bar of the last frame: its length, m, and where it lies, px (row, first and last column).
  struct ScaleBar {
    double metres = 0;
    int row = 0, col0 = 0, col1 = 0;
  };
  /// The scale bar of the last frame (metres = 0 when the overlay is off).
  const ScaleBar& scale_bar() const { return scale_bar_; }
  /// The colour agent i of `f` is drawn in.
  Rgba8 agent_color(const sim::FrameView& f, std::size_t i) const;
  /// Legend swatches of the last frame: centre (col, row) px and colour.
  struct Swatch {
    int col = 0, row = 0;
    Rgba8 color;
  };
  /// The legend swatches (mode colours, or the colour bar's ends) of the last frame.
  const std::vector<Swatch>& swatches() const { return swatches_; }
  /// Whether the last frame drew the fleet as a density field (video.draw, or auto by zoom).
  bool drew_density() const { return density_on_; }
  /// The density field of the last frame (null unless drew_density()).
  const DensityGrid* density_grid() const { return density_on_ ? density_grid_.get() : nullptr; }
  /// The camera (its box of interest, for tests).
  const Camera& camera() const { return camera_; }
  /// The context, for helpers (readback) that need it current.
  EglContext& context() { return context_; }
  /// Samples per pixel actually used (msaa clamped to GL_MAX_SAMPLES).
  int samples() const { return samples_; }

 private:
  struct ShapeVertex {
    float x, y;    // world position relative to the view centre, m
    float ox, oy;  // offset in pixels, y up
    Rgba8 color;
  };
  void update_trails(const sim::FrameView& f);
  void build_shapes(const sim::FrameView& f, double cx, double cy);
  void build_lines(const sim::FrameView& f, double cx, double cy);
  void draw_shapes(unsigned mode, const std::vector<ShapeVertex>& v);
  std::vector<std::string> overlay_lines(const sim::FrameView& f, double bar_metres, bool density) const;
  bool choose_density() const;
  bool needs_host_columns(const sim::FrameView& f) const;
  void draw_density(const sim::FrameView& f);
  void build_legend(const std::vector<std::string>& lines, double cx, double cy);
  void reserve_overlay_strip(const sim::FrameView& f);

  EglContext context_;  // first member: everything below needs it current
  RenderOptions options_;
  Camera camera_;
  ViewBounds view_;
  double ppm_ = 1;      // pixels per metre in the last frame
  float agent_px_ = 8;  // triangle length, px
  int samples_ = 0;
  unsigned msaa_fbo_ = 0, msaa_rb_ = 0, resolve_fbo_ = 0, resolve_rb_ = 0;
  unsigned agent_program_ = 0, shape_program_ = 0;
  unsigned agent_vao_ = 0, agent_mesh_vbo_ = 0, agent_instance_vbo_ = 0;
  unsigned shape_vao_ = 0, shape_vbo_ = 0;
  int ua_scale_ = -1, ua_half_ = -1, ua_size_ = -1;
  int us_scale_ = -1, us_half_ = -1;
  std::size_t instance_capacity_ = 0;
  std::unique_ptr<TextOverlay> overlay_;
  PixelRect overlay_rect_;
  // Trails: history_[slot * trail_agents_ + i], slot = frame index mod trail_length.
  std::vector<double> history_x_, history_y_;
  std::size_t trail_agents_ = 0, trail_frames_ = 0, trail_head_ = 0;
  bool trail_note_ = false, link_note_ = false;
  std::vector<ShapeVertex> shapes_, lines_, legend_;
  ScaleBar scale_bar_;
  std::vector<Swatch> swatches_;
  int strip_px_ = 0;         // width of the overlay's strip at the left, px (nothing else is drawn there)
  bool density_on_ = false;  // the last frame drew the density field
  std::unique_ptr<DensityLayer> density_layer_;
  std::unique_ptr<DensityGrid> density_grid_;
};

}  // namespace shoal::render
