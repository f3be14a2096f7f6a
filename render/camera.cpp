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

// The fitted or centroid-following view (fit, follow), from the frame's summary: the live
// agents (every agent when none is live).
ViewBounds Camera::fit_view(const sim::FrameView& f) const {
  if (f.x.empty()) return fit_aspect(fixed_);
  const kernels::SummaryPart s = f.summary ? *f.summary : sim::summarize(f);
  // Captured agents are out of the game; frame the live fleet, unless every agent is captured.
  const double live = s.forage + s.evade + s.other;
  const bool any_live = live > 0;
  if (mode_ == CameraMode::kFollow) {  // (action falls back to fit, below)
    const double k = any_live ? live : static_cast<double>(f.x.size());
    const double cx = (any_live ? s.live_sx : s.all_sx) / k, cy = (any_live ? s.live_sy : s.all_sy) / k;
    const double hw = 0.5 * (fixed_.xmax - fixed_.xmin), hh = 0.5 * (fixed_.ymax - fixed_.ymin);
    return fit_aspect({cx - hw, cx + hw, cy - hh, cy + hh});
  }
  double xmin = any_live ? s.live_x0 : s.all_x0, xmax = any_live ? s.live_x1 : s.all_x1;
  double ymin = any_live ? s.live_y0 : s.all_y0, ymax = any_live ? s.live_y1 : s.all_y1;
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
  ViewBounds target;
  bool have_interest = false;
  double bx0 = 0, bx1 = 0, by0 = 0, by1 = 0;  // box of interest
  if (f.has_predator) {
    const double rp = f.r_p > 0 ? f.r_p : 10.0;
    // The box of the agents of interest (the summary's) around the predator's own r_p box.
    const kernels::SummaryPart s = f.summary ? *f.summary : sim::summarize(f);
    bx0 = std::min(f.predator_x - rp, s.int_x0), bx1 = std::max(f.predator_x + rp, s.int_x1);
    by0 = std::min(f.predator_y - rp, s.int_y0), by1 = std::max(f.predator_y + rp, s.int_y1);
    have_interest = true;
    // Context: the box plus r_p on each side, at least 4 r_p (and 40 m) high.
    const double least = action_height_ > 0 ? 0.5 * action_height_ : std::max(2 * rp, 20.0);
    const double hh = std::max({0.5 * (by1 - by0) + rp, 0.5 * (bx1 - bx0) / aspect + rp, least});
    // Centred on the predator (the box's centre jumps as agents start and stop evading), wide
    // enough for the box on either side.
    const double hx = std::max(f.predator_x - bx0, bx1 - f.predator_x),
                 hy = std::max(f.predator_y - by0, by1 - f.predator_y);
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
