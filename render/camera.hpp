#pragma once
// Which part of the plane a frame shows: the scene's fixed bounds, the fleet's bounding box, a
// window of the fixed bounds' size that follows the fleet's centroid, or the action: the predator
// and the agents near it, smoothed over simulated time. Always the frame's aspect.
#include <string>

#include "scene/scene.hpp"
#include "sim/frame.hpp"

namespace shoal::render {

/// A view rectangle in world coordinates, m.
struct ViewBounds {
  double xmin = 0, xmax = 1, ymin = 0, ymax = 1;
  /// Centre, m.
  double cx() const { return 0.5 * (xmin + xmax); }
  /// Centre, m.
  double cy() const { return 0.5 * (ymin + ymax); }
};

/// How the camera moves (video.camera).
using sim::CameraMode;

/// Picks the view of each frame; widens it to the frame's aspect so a metre is square on screen.
class Camera {
 public:
  /// `v` gives the mode and the fixed bounds; width/height in pixels.
  Camera(const sim::SceneParams::Video& v, int width, int height);
  /// The view for this frame (the action camera remembers the last view: call once per frame, in order).
  ViewBounds view(const sim::FrameView& f);
  /// The action camera's box of interest in the last frame, m: the predator (with its inner
  /// ring) and every live agent evading or within 2 r_p of it; the view always contains it.
  const ViewBounds& interest() const { return interest_; }
  /// Pixels per metre of view `b` in this frame size.
  double pixels_per_metre(const ViewBounds& b) const { return width_ / (b.xmax - b.xmin); }

  /// The camera mode (fixed bounds need no agent positions).
  CameraMode mode() const { return mode_; }
  /// The fixed bounds' view, widened to the frame's aspect (what a fixed camera always shows).
  ViewBounds fixed_view() const { return fit_aspect(fixed_); }

 private:
  ViewBounds fit_aspect(ViewBounds b) const;
  ViewBounds fit_view(const sim::FrameView& f) const;
  ViewBounds action_view(const sim::FrameView& f);
  CameraMode mode_;
  double action_height_;  // m, 0 = 4 r_p
  // The action camera's state: centre and half-height of the last view, m, and its time, s.
  bool have_last_ = false;
  double last_t_ = 0, last_cx_ = 0, last_cy_ = 0, last_hh_ = 0;
  ViewBounds interest_;
  ViewBounds fixed_;
  double width_, height_;
};

}  // namespace shoal::render
