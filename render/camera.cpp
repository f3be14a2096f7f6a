#include "render/camera.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "kernels/types.hpp"
#include "render/render_error.hpp"

namespace shoal::render {


Camera::Camera(const sim::SceneParams::Video& v, int width, int height)
    : mode_(v.camera),
      fixed_{v.xmin, v.xmax, v.ymin, v.ymax},
      width_(width),
      height_(height) {
  if (!(v.xmax > v.xmin) || !(v.ymax > v.ymin))
    throw RenderError("video bounds are empty (need xmin < xmax and ymin < ymax)");
}

ViewBounds Camera::fit_aspect(ViewBounds b) const {
  // Widen the short side so one metre covers the same number of pixels in x and y.
  const double w = b.xmax - b.xmin, h = b.ymax - b.ymin;
  const double aspect = width_ / height_;
  if (w / h < aspect) {
    const double half = 0.5 * h * aspect;
    const double c = b.cx();
    b.xmin = c - half;
    b.xmax = c + half;
  } else {
    const double half = 0.5 * w / aspect;
    const double c = b.cy();
    b.ymin = c - half;
    b.ymax = c + half;
  }
  return b;
}

ViewBounds Camera::view(const sim::FrameView& f) const {
  if (mode_ == CameraMode::kFixed || f.x.empty()) return fit_aspect(fixed_);
  const auto captured = static_cast<std::uint8_t>(kernels::Mode::kCaptured);
  // Captured agents are out of the game; frame the live fleet, unless every agent is captured.
  const bool any_live = f.counts.forage + f.counts.evade > 0 ||
                        std::any_of(f.mode.begin(), f.mode.end(), [&](auto m) { return m != captured; });
  const std::size_t n = f.x.size();
  if (mode_ == CameraMode::kFollow) {
    double sx = 0, sy = 0;
    std::size_t k = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (any_live && !f.mode.empty() && f.mode[i] == captured) continue;
      sx += f.x[i];
      sy += f.y[i];
      ++k;
    }
    const double cx = sx / static_cast<double>(k), cy = sy / static_cast<double>(k);
    const double hw = 0.5 * (fixed_.xmax - fixed_.xmin), hh = 0.5 * (fixed_.ymax - fixed_.ymin);
    return fit_aspect({cx - hw, cx + hw, cy - hh, cy + hh});
  }
  double xmin = std::numeric_limits<double>::infinity(), xmax = -xmin, ymin = xmin, ymax = -xmin;
  for (std::size_t i = 0; i < n; ++i) {
    if (any_live && !f.mode.empty() && f.mode[i] == captured) continue;
    xmin = std::min(xmin, f.x[i]);
    xmax = std::max(xmax, f.x[i]);
    ymin = std::min(ymin, f.y[i]);
    ymax = std::max(ymax, f.y[i]);
  }
  // The predator and the food stay in view: the story of a thesis scene is between the three.
  if (f.has_predator) {
    xmin = std::min(xmin, f.predator_x);
    xmax = std::max(xmax, f.predator_x);
    ymin = std::min(ymin, f.predator_y);
    ymax = std::max(ymax, f.predator_y);
  }
  if (f.has_food) {
    xmin = std::min(xmin, f.food_x);
    xmax = std::max(xmax, f.food_x);
    ymin = std::min(ymin, f.food_y);
    ymax = std::max(ymax, f.food_y);
  }
  // A margin of 8 % of the extent (at least 3 m) keeps the outermost triangles and the predator's
  // inner ring on screen; a single agent still gets a 20 m window.
  const double extent = std::max({xmax - xmin, ymax - ymin, 20.0});
  const double margin = std::max(0.08 * extent, 3.0);
  const double cx = 0.5 * (xmin + xmax), cy = 0.5 * (ymin + ymax);
  const double hw = std::max(0.5 * (xmax - xmin), 10.0) + margin;
  const double hh = std::max(0.5 * (ymax - ymin), 10.0) + margin;
  return fit_aspect({cx - hw, cx + hw, cy - hh, cy + hh});
}

}  // namespace shoal::render
