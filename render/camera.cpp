#include "render/camera.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "kernels/types.hpp"
#include "render/render_error.hpp"

namespace shoal::render {


Camera::Camera(const sim::SceneParams::Video& v, int width, int height)
    : mode_(v.camera),
      action_height_(v.action_height),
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

ViewBounds Camera::view(const sim::FrameView& f) {
  if (mode_ == CameraMode::kAction) return action_view(f);
  if (mode_ == CameraMode::kFixed || f.x.empty()) return fit_aspect(fixed_);
  return fit_view(f);
}

// The fitted or centroid-following view (fit, follow).
ViewBounds Camera::fit_view(const sim::FrameView& f) const {
  if (f.x.empty()) return fit_aspect(fixed_);
  const auto captured = static_cast<std::uint8_t>(kernels::Mode::kCaptured);
  // Captured agents are out of the game; frame the live fleet, unless every agent is captured.
  const bool any_live = f.counts.forage + f.counts.evade > 0 ||
                        std::any_of(f.mode.begin(), f.mode.end(), [&](auto m) { return m != captured; });
  const std::size_t n = f.x.size();
  if (mode_ == CameraMode::kFollow) {  // (action falls back to fit, below)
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

// The action: the predator and the agents of interest (evading, or live within 2 r_p of it),
// framed with r_p of context around them, centred on the predator, at least video.action_height
// (default 4 r_p, and 40 m) high. The centre follows the target
// with a time constant of kActionTau seconds of simulated time and the zoom follows it in log
// scale, so the view glides instead of jumping; then the view is widened and shifted just enough
// to contain the box of interest, so no agent of interest is ever cut off. Without an active
// predator the target is the fitted view of the fleet. Everything is a function of the frames in
// order (serial, no threads): the same frames for any thread count, live or replayed.
ViewBounds Camera::action_view(const sim::FrameView& f) {
  constexpr double kActionTau = 1.5;  // s
  const double aspect = width_ / height_;
  const auto captured = static_cast<std::uint8_t>(kernels::Mode::kCaptured);
  const auto evade = static_cast<std::uint8_t>(kernels::Mode::kEvade);
  ViewBounds target;
  bool have_interest = false;
  double bx0 = 0, bx1 = 0, by0 = 0, by1 = 0;  // box of interest
  if (f.has_predator) {
    const double rp = f.r_p > 0 ? f.r_p : 10.0;
    bx0 = f.predator_x - rp, bx1 = f.predator_x + rp, by0 = f.predator_y - rp, by1 = f.predator_y + rp;
    const double near2 = 4.0 * rp * rp;
    for (std::size_t i = 0; i < f.x.size(); ++i) {
      const std::uint8_t m = f.mode.empty() ? 0 : f.mode[i];
      if (m == captured) continue;
      const double dx = f.x[i] - f.predator_x, dy = f.y[i] - f.predator_y;
      if (m != evade && !(dx * dx + dy * dy <= near2)) continue;
      bx0 = std::min(bx0, f.x[i]);
      bx1 = std::max(bx1, f.x[i]);
      by0 = std::min(by0, f.y[i]);
      by1 = std::max(by1, f.y[i]);
    }
    have_interest = true;
    // Context: the box plus r_p on each side, at least 4 r_p (and 40 m) high.
    const double least = action_height_ > 0 ? 0.5 * action_height_ : std::max(2 * rp, 20.0);
    const double hh = std::max({0.5 * (by1 - by0) + rp, 0.5 * (bx1 - bx0) / aspect + rp, least});
    // Centred on the predator (the box's centre jumps as agents start and stop evading), wide
    // enough for the box on either side.
    const double hx = std::max(f.predator_x - bx0, bx1 - f.predator_x), hy = std::max(f.predator_y - by0, by1 - f.predator_y);
    const double hh2 = std::max({hh, hy + rp, hx / aspect + rp});
    target = {f.predator_x - hh2 * aspect, f.predator_x + hh2 * aspect, f.predator_y - hh2, f.predator_y + hh2};
  } else {
    target = fit_view(f);
  }
  double cx = target.cx(), cy = target.cy(), hh = 0.5 * (target.ymax - target.ymin);
  hh = std::max(hh, 0.5 * (target.xmax - target.xmin) / aspect);
  const double dt = f.t - last_t_;
  if (have_last_ && dt > 0 && std::isfinite(dt)) {
    const double a = 1.0 - std::exp(-dt / kActionTau);
    cx = last_cx_ + a * (cx - last_cx_);
    cy = last_cy_ + a * (cy - last_cy_);
    hh = last_hh_ * std::pow(hh / last_hh_, a);
  }
  if (have_interest) {
    // Never cut off an agent of interest: grow to hold the box (with a margin), then shift into it.
    hh = std::max({hh, 0.5 * (by1 - by0) / 0.95, 0.5 * (bx1 - bx0) / (0.95 * aspect)});
    const double hw = hh * aspect;
    auto hold = [](double c, double lo, double hi) { return lo <= hi ? std::clamp(c, lo, hi) : 0.5 * (lo + hi); };
    cx = hold(cx, bx1 + 0.05 * hw - hw, bx0 - 0.05 * hw + hw);
    cy = hold(cy, by1 + 0.05 * hh - hh, by0 - 0.05 * hh + hh);
    interest_ = {bx0, bx1, by0, by1};
  } else {
    interest_ = {cx, cx, cy, cy};
  }
  have_last_ = true;
  last_t_ = f.t;
  last_cx_ = cx;
  last_cy_ = cy;
  last_hh_ = hh;
  return {cx - hh * aspect, cx + hh * aspect, cy - hh, cy + hh};
}

}  // namespace shoal::render
