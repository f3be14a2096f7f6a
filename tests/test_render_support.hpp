#pragma once
// Helpers for the render tests: a small fleet that yields FrameViews, pixel access, no display.
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "render/renderer.hpp"
#include "scene/scene.hpp"
#include "sim/frame.hpp"

namespace shoal::test {

/// Owns the columns a FrameView points into.
struct ToyFleet {
  std::vector<double> x, y, theta;
  std::vector<std::uint8_t> mode;
  std::vector<std::int32_t> neighbors;
  std::int32_t max_neighbors = 0;
  sim::FrameView extra;  ///< predator, food, r_p, t, step, counts: copied into view()

  /// Adds an agent at (x, y) m, heading theta rad, in mode m.
  void add(double ax, double ay, double th, std::uint8_t m) {
    x.push_back(ax);
    y.push_back(ay);
    theta.push_back(th);
    mode.push_back(m);
  }
  /// The frame over the current columns.
  sim::FrameView view() const {
    sim::FrameView f = extra;
    f.x = x;
    f.y = y;
    f.theta = theta;
    f.mode = mode;
    f.neighbors = neighbors;
    f.max_neighbors = max_neighbors;
    return f;
  }
};

/// A fixed-camera scene of w x h px showing [0, 100] x [0, 100] m (wider in x to keep aspect).
inline sim::SceneParams fixed_scene(int w = 320, int h = 240) {
  sim::SceneParams p;
  p.scene.name = "render test";
  p.video.width = w;
  p.video.height = h;
  p.video.camera = sim::CameraMode::kFixed;
  p.video.xmin = 0;
  p.video.xmax = 100;
  p.video.ymin = 0;
  p.video.ymax = 100;
  p.video.trails = false;
  p.video.links = false;
  p.navigation.spacing = 10;  // darts of 0.35 r = 3.5 m, 8 px here: big enough to probe
  return p;
}

/// Pixel (col, row) of a top-row-first RGBA frame.
inline render::Rgba8 pixel(const std::vector<std::uint8_t>& rgba, int width, int col, int row) {
  const std::size_t i =
      (static_cast<std::size_t>(row) * static_cast<std::size_t>(width) + static_cast<std::size_t>(col)) * 4;
  return {rgba[i], rgba[i + 1], rgba[i + 2], rgba[i + 3]};
}

/// Largest per-channel difference of two colours (alpha ignored).
inline int color_distance(render::Rgba8 a, render::Rgba8 b) {
  return std::max({std::abs(a.r - b.r), std::abs(a.g - b.g), std::abs(a.b - b.b)});
}

/// Render tests must never depend on a window system: drop the variables before any EGL call.
inline void forget_display() {
  unsetenv("DISPLAY");
  unsetenv("WAYLAND_DISPLAY");
}

}  // namespace shoal::test
