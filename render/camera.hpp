#pragma once
// Which part of the plane a frame shows: the scene's fixed bounds, the fleet's bounding box, or a
// window of the fixed bounds' size that follows the fleet's centroid. Always the frame's aspect.
#include <string>

#include "sim/frame.hpp"
#include "sim/scene.hpp"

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
  /// The view for this frame.
  ViewBounds view(const sim::FrameView& f) const;
  /// Pixels per metre of view `b` in this frame size.
  double pixels_per_metre(const ViewBounds& b) const { return width_ / (b.xmax - b.xmin); }

  /// The camera mode (fixed bounds need no agent positions).
  CameraMode mode() const { return mode_; }
 private:
  ViewBounds fit_aspect(ViewBounds b) const;
  CameraMode mode_;
  ViewBounds fixed_;
  double width_, height_;
};

}  // namespace shoal::render
