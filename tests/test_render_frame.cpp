// Pixels of rendered frames: agents light the expected pixels in their mode's colour, an empty
// scene is only background, the overlay is not empty, predator, rings, food, trails and links
// land where the geometry says. Runs on llvmpipe in CI. Over 600 lines on purpose: every case
// shares the renderer set-up and the pixel probes at the top.
#include <gtest/gtest.h>

#include <omp.h>

#include <cmath>
#include <numbers>
#include <set>

#include "gpu/gl_context.hpp"
#include "gpu/gpu_error.hpp"
#include "kernels/types.hpp"
#include "render/density.hpp"
#include "render/render_error.hpp"
#include "render/renderer.hpp"
#include "tests/test_render_support.hpp"

namespace shoal {
namespace {

using render::palette::kBackground;
using test::color_distance;
using test::pixel;

class RenderFrame : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { test::forget_display(); }

  // Renders `fleet` with scene `p` (overlay off unless asked) and returns the frame.
  std::vector<std::uint8_t> render(const sim::SceneParams& p, const test::ToyFleet& fleet, bool overlay = false) {
    render::RenderOptions o = render::render_options(p);
    o.overlay = overlay;
    renderer_ = std::make_unique<render::Renderer>(o, p.video);
    renderer_->draw(fleet.view());
    std::vector<std::uint8_t> rgba;
    renderer_->read_pixels(rgba);
    return rgba;
  }
  render::Rgba8 at_world(const std::vector<std::uint8_t>& rgba, double x, double y) const {
    const auto [c, r] = renderer_->to_pixel(x, y);
    return pixel(rgba, renderer_->width(), static_cast<int>(std::floor(c)), static_cast<int>(std::floor(r)));
  }
  std::unique_ptr<render::Renderer> renderer_;
};

TEST_F(RenderFrame, EmptySceneIsOnlyBackground) {
  const auto p = test::fixed_scene();
  const auto rgba = render(p, test::ToyFleet{});
  ASSERT_EQ(rgba.size(), 320u * 240u * 4u);
  for (int r = 0; r < 240; ++r)
    for (int c = 0; c < 320; ++c) ASSERT_EQ(pixel(rgba, 320, c, r), kBackground) << "pixel " << c << "," << r;
}

TEST_F(RenderFrame, AgentsLightTheirPixelsInTheirModeColour) {
  const auto p = test::fixed_scene();
  test::ToyFleet fleet;
  fleet.add(20, 20, 0.0, 0);                    // forage, bottom left
  fleet.add(80, 30, std::numbers::pi / 2, 1);   // evade, bottom right
  fleet.add(50, 80, -std::numbers::pi / 4, 2);  // captured, top
  const auto rgba = render(p, fleet);
  EXPECT_EQ(at_world(rgba, 20, 20), render::palette::kForage);
  EXPECT_EQ(at_world(rgba, 80, 30), render::palette::kEvade);
  EXPECT_EQ(at_world(rgba, 50, 80), render::palette::kCaptured);
  // Image orientation: the agent at y = 80 m is in the top half of the image, y = 20 m bottom.
  EXPECT_LT(renderer_->to_pixel(50, 80).second, 120);
  EXPECT_GT(renderer_->to_pixel(20, 20).second, 120);
  // Far from every agent: background.
  EXPECT_EQ(at_world(rgba, 50, 40), kBackground);
  EXPECT_EQ(at_world(rgba, 5, 95), kBackground);
  // Count the lit pixels: three small darts, nothing else.
  int lit = 0;
  for (int r = 0; r < 240; ++r)
    for (int c = 0; c < 320; ++c) lit += pixel(rgba, 320, c, r) != kBackground;
  EXPECT_GT(lit, 3 * 6);
  EXPECT_LT(lit, 3 * 200);
}

TEST_F(RenderFrame, HeadingPointsTheDart) {
  // A dart heading +x reaches further right of its position than left of it, and vice versa.
  auto p = test::fixed_scene();
  test::ToyFleet east, west;
  east.add(50, 50, 0.0, 0);
  west.add(50, 50, std::numbers::pi, 0);
  // Reach of the lit pixels right minus left of the position, over the rows near it: the nose
  // is 0.65 of the dart's length ahead, the tail 0.35 behind.
  auto reach = [&](const std::vector<std::uint8_t>& rgba) {
    const auto [c, r] = renderer_->to_pixel(50, 50);
    double right = 0, left = 0;
    for (int row = static_cast<int>(r) - 6; row <= static_cast<int>(r) + 6; ++row)
      for (int col = static_cast<int>(c) - 12; col <= static_cast<int>(c) + 12; ++col)
        if (pixel(rgba, 320, col, row) != kBackground) {
          right = std::max(right, col + 0.5 - c);
          left = std::max(left, c - (col + 0.5));
        }
    return right - left;
  };
  EXPECT_GT(reach(render(p, east)), 1);
  EXPECT_LT(reach(render(p, west)), -1);
}

TEST_F(RenderFrame, PredatorRingsAndFood) {
  const auto p = test::fixed_scene();
  test::ToyFleet fleet;
  fleet.extra.has_predator = true;
  fleet.extra.predator_x = 40;
  fleet.extra.predator_y = 50;
  fleet.extra.r_p = 10;
  fleet.extra.has_food = true;
  fleet.extra.food_x = 85;
  fleet.extra.food_y = 85;
  const auto rgba = render(p, fleet);
  EXPECT_EQ(at_world(rgba, 40, 50), render::palette::kPredator);
  EXPECT_EQ(at_world(rgba, 85, 85), render::palette::kFood);
  // On each ring (r_p and 2 r_p, 2.5 px wide), at four compass points, within 1 px.
  auto near_color = [&](double x, double y, render::Rgba8 want) {
    const auto [c, r] = renderer_->to_pixel(x, y);
    for (int dr = -1; dr <= 1; ++dr)
      for (int dc = -1; dc <= 1; ++dc)
        if (color_distance(pixel(rgba, 320, static_cast<int>(c) + dc, static_cast<int>(r) + dr), want) <= 8)
          return true;
    return false;
  };
  for (double a : {0.0, 0.5 * std::numbers::pi, std::numbers::pi, 1.5 * std::numbers::pi}) {
    EXPECT_TRUE(near_color(40 + 10 * std::cos(a), 50 + 10 * std::sin(a), render::palette::kRingInner)) << a;
    EXPECT_TRUE(near_color(40 + 20 * std::cos(a), 50 + 20 * std::sin(a), render::palette::kRingOuter)) << a;
  }
  // Between the rings: background.
  EXPECT_EQ(at_world(rgba, 40 + 15, 50), kBackground);
}

TEST_F(RenderFrame, OverlayTextIsDrawnAndStaysInItsBox) {
  const auto p = test::fixed_scene(640, 360);
  test::ToyFleet fleet;
  fleet.extra.t = 12.5;
  fleet.extra.step = 42;
  const auto rgba = render(p, fleet, /*overlay=*/true);
  const render::PixelRect box = renderer_->overlay_rect();
  ASSERT_GT(box.x1, 100);  // three lines of text at ~14 px
  ASSERT_GT(box.y1, 30);
  int bright = 0, outside = 0;
  for (int r = 0; r < 360; ++r)
    for (int c = 0; c < 640; ++c) {
      const render::Rgba8 px = pixel(rgba, 640, c, r);
      const bool inside = c < box.x1 && r < box.y1;
      if (inside)
        bright += px.r > 150 && px.g > 150 && px.b > 150;  // glyph pixels are near white
      else
        outside += px != kBackground;
    }
  EXPECT_GT(bright, 100);
  EXPECT_EQ(outside, 0);
}

TEST_F(RenderFrame, TrailsFollowAMovingAgentAndFade) {
  auto p = test::fixed_scene();
  p.video.trails = true;
  p.video.trail_length = 30;
  render::RenderOptions o = render::render_options(p);
  o.overlay = false;
  render::Renderer r(o, p.video);
  test::ToyFleet fleet;
  fleet.add(10, 50, 0.0, 0);
  for (int k = 0; k < 20; ++k) {
    fleet.x[0] = 10 + 2.0 * k;  // moves 2 m a frame to the right
    r.draw(fleet.view());
  }
  std::vector<std::uint8_t> rgba;
  r.read_pixels(rgba);
  auto px_at = [&](double x) {
    const auto [c, row] = r.to_pixel(x, 50);
    return pixel(rgba, 320, static_cast<int>(c), static_cast<int>(row));
  };
  const render::Rgba8 recent = px_at(40), old = px_at(12);
  // The trail is the forage colour blended onto the background: bluer than background, and
  // the older part fainter than the recent part.
  EXPECT_GT(recent.b, kBackground.b + 40);
  EXPECT_GT(old.b, kBackground.b);
  EXPECT_GT(recent.b, old.b);
  EXPECT_EQ(px_at(70), kBackground);  // ahead of the agent: nothing
}

TEST_F(RenderFrame, LinksJoinNeighbours) {
  auto p = test::fixed_scene();
  p.video.links = true;
  test::ToyFleet fleet;
  fleet.add(20, 50, 0.0, 0);
  fleet.add(60, 50, 0.0, 0);
  fleet.add(60, 90, 0.0, 0);
  fleet.max_neighbors = 2;
  fleet.neighbors = {1, -1, 0, -1, -1, -1};  // 0 <-> 1 linked; 2 alone
  const auto rgba = render(p, fleet);
  const render::Rgba8 mid = at_world(rgba, 40, 50);
  EXPECT_GT(color_distance(mid, kBackground), 20);
  EXPECT_EQ(at_world(rgba, 60, 70), kBackground);  // no link 1 - 2
}

TEST_F(RenderFrame, FitCameraKeepsEveryAgentOnScreen) {
  auto p = test::fixed_scene();
  p.video.camera = sim::CameraMode::kFit;
  test::ToyFleet fleet;
  fleet.add(-500, 200, 0, 0);
  fleet.add(300, -100, 0, 1);
  fleet.add(1000, 900, 0, 0);
  const auto rgba = render(p, fleet);
  for (std::size_t i = 0; i < fleet.x.size(); ++i) {
    const auto [c, r] = renderer_->to_pixel(fleet.x[i], fleet.y[i]);
    EXPECT_GT(c, 0);
    EXPECT_LT(c, 320);
    EXPECT_GT(r, 0);
    EXPECT_LT(r, 240);
    EXPECT_NE(at_world(rgba, fleet.x[i], fleet.y[i]), kBackground);
  }
}

TEST_F(RenderFrame, FollowCameraCentresTheCentroid) {
  auto p = test::fixed_scene();
  p.video.camera = sim::CameraMode::kFollow;
  test::ToyFleet fleet;
  fleet.add(1000, 2000, 0, 0);
  fleet.add(1010, 2010, 0, 0);
  fleet.add(5000, 5000, 0, 2);  // captured: out of the centroid
  render(p, fleet);
  EXPECT_NEAR(renderer_->view().cx(), 1005, 1e-9);
  EXPECT_NEAR(renderer_->view().cy(), 2005, 1e-9);
}

TEST_F(RenderFrame, ColourBySpeedAndHeadingFollowTheRamp) {
  auto p = test::fixed_scene();
  p.video.color_by = sim::ColorBy::kSpeed;
  test::ToyFleet fleet;
  fleet.add(20, 50, 0.0, 0);
  fleet.add(80, 50, 0.0, 1);
  fleet.add(50, 80, 0.0, 2);                         // captured: grey whatever the colouring
  const std::vector<double> u1 = {0.0, 100.0, 1.0};  // slowest, beyond the top of the bar
  sim::FrameView v = fleet.view();
  v.u1 = u1;
  render::RenderOptions o = render::render_options(p);
  o.overlay = false;
  renderer_ = std::make_unique<render::Renderer>(o, p.video);
  renderer_->draw(v);
  std::vector<std::uint8_t> rgba;
  renderer_->read_pixels(rgba);
  EXPECT_EQ(at_world(rgba, 20, 50), render::ramp_color(0.0, false));
  EXPECT_EQ(at_world(rgba, 80, 50), render::ramp_color(1.0, false));
  EXPECT_EQ(at_world(rgba, 50, 80), render::palette::kCaptured);
  EXPECT_NE(render::ramp_color(0.0, false), render::ramp_color(1.0, false));
  // Heading: a cyclic ramp, so -pi and pi look the same; +-pi/2 differ.
  p.video.color_by = sim::ColorBy::kHeading;
  test::ToyFleet h;
  h.add(20, 50, std::numbers::pi, 0);
  h.add(50, 50, -std::numbers::pi, 0);
  h.add(80, 50, std::numbers::pi / 2, 0);
  const auto px = render(p, h);
  EXPECT_EQ(color_distance(at_world(px, 20, 50), at_world(px, 50, 50)), 0);
  EXPECT_GT(color_distance(at_world(px, 20, 50), at_world(px, 80, 50)), 60);
}

// The overlay lies left of the picture (the fitted view never puts an agent under it), holds a
// swatch for every mode, the predator and the food, and a scale bar as long as it says.
TEST_F(RenderFrame, LegendAndScaleBarBesideThePicture) {
  auto p = test::fixed_scene(800, 450);
  p.video.camera = sim::CameraMode::kFit;
  test::ToyFleet fleet;
  for (int k = 0; k < 30; ++k) fleet.add(-40.0 + 3 * k, 10.0 * (k % 5), 0.3 * k, static_cast<std::uint8_t>(k % 3));
  fleet.extra.has_predator = true;
  fleet.extra.predator_x = -45;
  fleet.extra.predator_y = 60;
  fleet.extra.r_p = 12;
  fleet.extra.has_food = true;
  fleet.extra.food_x = 60;
  fleet.extra.food_y = 70;
  fleet.extra.counts = {10, 10, 10};
  const auto rgba = render(p, fleet, /*overlay=*/true);
  const render::PixelRect box = renderer_->overlay_rect();
  for (std::size_t i = 0; i < fleet.x.size(); ++i)
    EXPECT_GT(renderer_->to_pixel(fleet.x[i], fleet.y[i]).first, box.x1 + 4) << i;
  EXPECT_GT(renderer_->to_pixel(fleet.extra.predator_x - fleet.extra.r_p, 0).first, box.x1);
  // Below the box, in the strip, nothing but the background, whatever the camera frames.
  for (int r = box.y1 + 1; r < 450; ++r)
    for (int c = 0; c < box.x1; ++c) {
      ASSERT_EQ(pixel(rgba, 800, c, r), kBackground) << c << "," << r;
    }
  // One swatch per mode, predator and food, each drawn in its colour.
  const std::vector<render::Rgba8> want = {render::palette::kForage, render::palette::kEvade,
                                           render::palette::kCaptured, render::palette::kPredator,
                                           render::palette::kFood};
  ASSERT_EQ(renderer_->swatches().size(), want.size());
  for (std::size_t k = 0; k < want.size(); ++k) {
    const auto& s = renderer_->swatches()[k];
    EXPECT_EQ(s.color, want[k]) << k;
    EXPECT_LE(color_distance(pixel(rgba, 800, s.col, s.row), want[k]), 8) << k;
  }
  // The scale bar: bright pixels along its row, its length the metres it names at this zoom.
  const auto& bar = renderer_->scale_bar();
  ASSERT_GT(bar.metres, 0);
  const double ppm = renderer_->to_pixel(1, 0).first - renderer_->to_pixel(0, 0).first;
  EXPECT_NEAR(bar.col1 - bar.col0 + 1, bar.metres * ppm, 2.0);
  EXPECT_LT(bar.col1, box.x1);
  for (int c = bar.col0; c <= bar.col1; ++c) EXPECT_GT(pixel(rgba, 800, c, bar.row).r, 200) << c;
  const double lead = bar.metres / std::pow(10.0, std::floor(std::log10(bar.metres)));
  EXPECT_TRUE(std::fabs(lead - 1) < 1e-9 || std::fabs(lead - 2) < 1e-9 || std::fabs(lead - 5) < 1e-9) << bar.metres;
}

// A fixed camera framing only part of the fleet: agents outside the view never show in the strip.
TEST_F(RenderFrame, FixedCameraLeavesTheOverlayStripClear) {
  auto p = test::fixed_scene(800, 450);
  test::ToyFleet fleet;
  for (int k = 0; k < 200; ++k) fleet.add(-300.0 + 3 * k, 50, 0, 0);  // far beyond both sides of [0, 100]
  const auto rgba = render(p, fleet, /*overlay=*/true);
  const render::PixelRect box = renderer_->overlay_rect();
  int lit_right = 0;
  for (int r = 0; r < 450; ++r)
    for (int c = 0; c < 800; ++c) {
      const bool in_strip = c < box.x1;
      const render::Rgba8 px = pixel(rgba, 800, c, r);
      if (in_strip && r > box.y1) {
        ASSERT_EQ(px, kBackground) << c << "," << r;
      }
      if (!in_strip) lit_right += px != kBackground;
    }
  EXPECT_GT(lit_right, 100);
}

TEST_F(RenderFrame, ColourBarEndsMatchTheRamp) {
  auto p = test::fixed_scene(800, 450);
  p.video.color_by = sim::ColorBy::kTrackingError;
  test::ToyFleet fleet;
  fleet.add(50, 50, 0, 0);
  const auto rgba = render(p, fleet, /*overlay=*/true);
  // Captured swatch, then the colour bar's two ends (no mode swatches for forage and evade).
  const auto& s = renderer_->swatches();
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[0].color, render::palette::kCaptured);
  EXPECT_LE(color_distance(pixel(rgba, 800, s[1].col, s[1].row), render::ramp_color(0, false)), 12);
  EXPECT_LE(color_distance(pixel(rgba, 800, s[2].col, s[2].row), render::ramp_color(1, false)), 12);
}

// Colour by estimate error: an agent's colour is the ramp at |w - truth| / the bar's top, for the
// food estimate w^f and the predator estimate w^p; without the estimates, the mode colour.
TEST_F(RenderFrame, ColourByEstimateErrorIsTheRampAtTheComputedError) {
  auto p = test::fixed_scene();
  p.video.color_by = sim::ColorBy::kFoodEstimateError;
  const double top = render::render_options(p).value_max;  // r / 4
  EXPECT_DOUBLE_EQ(top, 0.25 * p.navigation.spacing);
  p.video.color_by = sim::ColorBy::kPredatorEstimateError;
  const double ptop = render::render_options(p).value_max;  // r_p
  EXPECT_DOUBLE_EQ(ptop, p.navigation.r_p);
  test::ToyFleet fleet;
  fleet.add(20, 50, 0.0, 0);
  fleet.add(50, 50, 0.0, 1);
  fleet.add(80, 50, 0.0, 0);
  fleet.extra.has_food = true;
  fleet.extra.food_x = 90;
  fleet.extra.food_y = 90;
  fleet.extra.has_predator = true;
  fleet.extra.predator_x = 50;
  fleet.extra.predator_y = 10;
  fleet.extra.r_p = 0;  // no rings over the agents
  // Errors 0, 0.3 top (a 3-4-5 triangle), and far beyond the top.
  const std::vector<double> wfx = {90, 90 + 0.18 * top, 90 + 50 * top}, wfy = {90, 90 + 0.24 * top, 90};
  const std::vector<double> wpx = {50 + 0.6 * ptop, 50, 50}, wpy = {10, 10, 10 - 0.8 * ptop};
  auto draw = [&](sim::ColorBy by, bool with_estimates) {
    p.video.color_by = by;
    render::RenderOptions o = render::render_options(p);
    o.overlay = false;
    renderer_ = std::make_unique<render::Renderer>(o, p.video);
    sim::FrameView v = fleet.view();
    if (with_estimates) {
      v.wf_x = wfx;
      v.wf_y = wfy;
      v.wp_x = wpx;
      v.wp_y = wpy;
    }
    renderer_->draw(v);
    std::vector<std::uint8_t> rgba;
    renderer_->read_pixels(rgba);
    return rgba;
  };
  auto px = draw(sim::ColorBy::kFoodEstimateError, true);
  EXPECT_EQ(at_world(px, 20, 50), render::ramp_color(0.0, false));
  EXPECT_EQ(at_world(px, 50, 50), render::ramp_color(0.3, false));
  EXPECT_EQ(at_world(px, 80, 50), render::ramp_color(1.0, false));
  EXPECT_NE(render::ramp_color(0.3, false), render::ramp_color(0.0, false));
  px = draw(sim::ColorBy::kPredatorEstimateError, true);
  EXPECT_EQ(at_world(px, 20, 50), render::ramp_color(0.6, false));
  EXPECT_EQ(at_world(px, 50, 50), render::ramp_color(0.0, false));
  EXPECT_EQ(at_world(px, 80, 50), render::ramp_color(0.8, false));
  // No estimates in the frame (navigation off): the mode colours.
  px = draw(sim::ColorBy::kFoodEstimateError, false);
  EXPECT_EQ(at_world(px, 20, 50), render::palette::kForage);
  EXPECT_EQ(at_world(px, 50, 50), render::palette::kEvade);
}

namespace {

// A predator driving through a lattice at speed 3 m/s, with jitter of +-1 m on its position;
// agents within 1.2 r_p of it evade. One frame per 0.3 s.
struct Chase {
  test::ToyFleet fleet;
  double px0 = -50, py0 = 100, speed = 3;
  Chase() {
    for (int i = 0; i < 60; ++i)
      for (int j = 0; j < 40; ++j) fleet.add(8.0 * i, 8.0 * j, 0.0, 0);
    fleet.extra.has_predator = true;
    fleet.extra.r_p = 12;
  }
  sim::FrameView frame(int k, double jitter) {
    fleet.extra.t = 0.3 * k;
    fleet.extra.step = k;
    const double wobble = jitter * ((k * 5) % 13 - 6) / 6.0;  // deterministic, +-jitter
    fleet.extra.predator_x = px0 + speed * fleet.extra.t + wobble;
    fleet.extra.predator_y = py0 + 0.5 * wobble;
    for (std::size_t i = 0; i < fleet.x.size(); ++i) {
      const double d = std::hypot(fleet.x[i] - fleet.extra.predator_x, fleet.y[i] - fleet.extra.predator_y);
      fleet.mode[i] = d < 1.2 * fleet.extra.r_p ? 1 : 0;
    }
    return fleet.view();
  }
};

}  // namespace

// The action camera frames the predator and the agents near it over a whole run: they are in
// the picture (right of the overlay) in every frame, the view is much smaller than the fleet,
// and a jittering predator does not make the view jitter.
TEST_F(RenderFrame, ActionCameraKeepsThePredatorInTheFrameAndGlides) {
  auto p = test::fixed_scene(640, 360);
  p.video.camera = sim::CameraMode::kAction;
  render::RenderOptions o = render::render_options(p);
  o.overlay = true;
  render::Renderer r(o, p.video);
  Chase chase;
  double last_cx = 0;
  double max_step = 0;
  std::vector<double> cx;
  const int frames = 160;  // the predator crosses the 480 m lattice
  for (int k = 0; k < frames; ++k) {
    const sim::FrameView f = chase.frame(k, 1.0);
    r.draw(f);
    const int left = r.overlay_rect().x1;
    auto inside = [&](double x, double y, double pad_px) {
      const auto [c, row] = r.to_pixel(x, y);
      return c > left + pad_px && c < 640 - pad_px && row > pad_px && row < 360 - pad_px;
    };
    ASSERT_TRUE(inside(f.predator_x, f.predator_y, 2)) << "frame " << k;
    for (std::size_t i = 0; i < f.x.size(); ++i)
      if (f.mode[i] == 1) {
        ASSERT_TRUE(inside(f.x[i], f.y[i], 1)) << "frame " << k << " agent " << i;
      }
    // Zoomed on the action, not the 320 m tall fleet (the overlay's strip makes the view taller).
    EXPECT_LT(r.view().ymax - r.view().ymin, 150) << k;
    if (k > 20) max_step = std::max(max_step, std::fabs(r.view().cx() - last_cx));
    last_cx = r.view().cx();
    cx.push_back(r.view().cx());
  }
  // The predator's own steps: 0.9 m a frame plus up to 0.8 m of jitter.
  double raw = 0;
  for (int k = 21; k < frames; ++k) {
    Chase a, b;
    raw = std::max(raw, std::fabs(a.frame(k, 1.0).predator_x - b.frame(k - 1, 1.0).predator_x));
  }
  EXPECT_GT(raw, 1.7);
  EXPECT_LT(max_step, 1.25);  // the steady 0.9 m and a little, never the jittered 1.7 m
  // The same run without the predator's jitter: the views hardly differ (the jitter is smoothed away).
  render::Renderer calm(o, p.video);
  Chase steady;
  double differ = 0;
  for (int k = 0; k < frames; ++k) {
    calm.draw(steady.frame(k, 0.0));
    if (k > 20) differ = std::max(differ, std::fabs(calm.view().cx() - cx[static_cast<std::size_t>(k)]));
  }
  EXPECT_LT(differ, 0.5);
}

// The view glides: after the predator jumps 100 m, the view does not jump with it, except as much
// as keeping it in the frame needs; then it catches up within a few seconds.
TEST_F(RenderFrame, ActionCameraSmoothsAJumpButNeverLosesThePredator) {
  auto p = test::fixed_scene(640, 360);
  p.video.camera = sim::CameraMode::kAction;
  render::Camera cam(p.video, 640, 360);
  Chase chase;
  chase.speed = 0;
  render::ViewBounds v;
  for (int k = 0; k < 30; ++k) v = cam.view(chase.frame(k, 0));
  const double before = v.cx();
  chase.px0 += 100;  // the predator is suddenly 100 m to the right
  const sim::FrameView f = chase.frame(30, 0);
  v = cam.view(f);
  EXPECT_LE(v.xmin, f.predator_x - 12);
  EXPECT_GE(v.xmax, f.predator_x + 12);
  EXPECT_LT(v.cx() - before, 95);  // held in view, not re-centred
  for (int k = 31; k < 60; ++k) v = cam.view(chase.frame(k, 0));
  EXPECT_NEAR(v.cx(), chase.fleet.extra.predator_x, 2.0);  // 9 s later: centred again
  // The same frames give the same views: a second camera fed the same run agrees exactly.
  render::Camera again(p.video, 640, 360);
  Chase c2;
  c2.speed = 0;
  render::ViewBounds w;
  for (int k = 0; k < 30; ++k) w = again.view(c2.frame(k, 0));
  c2.px0 += 100;
  for (int k = 30; k < 60; ++k) w = again.view(c2.frame(k, 0));
  EXPECT_EQ(w.xmin, v.xmin);
  EXPECT_EQ(w.ymax, v.ymax);
}

namespace {

// A sparse lattice at the desired spacing r = 4 m over [0, 400] x [0, 200] m and a cluster of
// 1681 agents about (300, 120) m whose spacing shrinks from 4 m at its rim to 0 at its centre.
test::ToyFleet dense_and_sparse() {
  test::ToyFleet fleet;
  for (int i = 0; i < 100; ++i)
    for (int j = 0; j < 50; ++j) fleet.add(2.0 + 4.0 * i, 2.0 + 4.0 * j, 0.3 * i, 0);
  // x = 300 + 40 u |u| for u in [-1, 1]: spacing 4 m at the rim, shrinking to 0 at the centre.
  for (int i = 0; i <= 40; ++i)
    for (int j = 0; j <= 40; ++j) {
      const double u = (i - 20) / 20.0, v = (j - 20) / 20.0;
      fleet.add(300.0 + 40 * u * std::fabs(u), 120.0 + 40 * v * std::fabs(v), 0.0, 0);
    }
  return fleet;
}

sim::SceneParams wide_scene() {
  auto p = test::fixed_scene(320, 180);
  p.video.xmin = 0;
  p.video.xmax = 400;
  p.video.ymin = 0;
  p.video.ymax = 225;
  p.navigation.spacing = 4;
  return p;
}

// Distinct colours in the rectangle [c0, c1) x [r0, r1) of a frame.
std::size_t distinct(const std::vector<std::uint8_t>& rgba, int w, int c0, int r0, int c1, int r1) {
  std::set<std::uint32_t> s;
  for (int r = r0; r < r1; ++r)
    for (int c = c0; c < c1; ++c) {
      const auto px = pixel(rgba, w, c, r);
      s.insert(static_cast<std::uint32_t>(px.r) << 16 | static_cast<std::uint32_t>(px.g) << 8 | px.b);
    }
  return s.size();
}

}  // namespace

// The density field: the sparse lattice reads about 1 agent per r^2, the cluster many; the
// cluster shows a gradient of colours where points are one flat blob; every cell's colour is
// the colour map's value for its density; the splat keeps the number of agents.
TEST_F(RenderFrame, DensityFieldShowsTheStructurePointsCannot) {
  auto p = wide_scene();  // 0.8 px per m: agents at r are 3.2 px apart, the cluster's centre much less
  p.video.msaa = 1;
  const test::ToyFleet fleet = dense_and_sparse();
  p.video.draw = sim::DrawMode::kDensity;
  const auto dens = render(p, fleet);
  ASSERT_TRUE(renderer_->drew_density());
  const render::DensityGrid* g = renderer_->density_grid();
  ASSERT_NE(g, nullptr);
  // Mass: the grid holds every agent (all are in view), in agents per r^2 times the cell's area.
  const double cell_m = g->cell_px / (renderer_->to_pixel(1, 0).first - renderer_->to_pixel(0, 0).first);
  double mass = 0;
  for (double v : g->value) mass += v * cell_m * cell_m / 16.0;
  EXPECT_NEAR(mass, static_cast<double>(fleet.x.size()), 1e-6 * static_cast<double>(fleet.x.size()));
  // Densities: the lattice's interior about 1 per r^2; the cluster's centre 64 (capped at the bar top).
  auto cell_at = [&](double x, double y) {
    const auto [c, r] = renderer_->to_pixel(x, y);
    return std::pair{static_cast<int>(c) / g->cell_px, static_cast<int>(r) / g->cell_px};
  };
  const auto [lc, lr] = cell_at(100, 100);
  EXPECT_NEAR(g->at(lc, lr), 1.0, 0.25);
  const auto [dc, dr] = cell_at(300, 120);
  EXPECT_GT(g->at(dc, dr), render::kDensityTop);
  // Pixels are the colour map's values of their cells.
  EXPECT_EQ(at_world(dens, 100, 100), render::density_color(g->at(lc, lr)));
  EXPECT_EQ(at_world(dens, 300, 120), render::ramp_color(1.0, false));
  EXPECT_NE(render::density_color(g->at(lc, lr)), render::ramp_color(1.0, false));
  // Over the cluster the field climbs through many colours; drawn as points, it is darts of one
  // colour on the plane (multisampling off: no blended edges).
  const auto [c0, r0] = renderer_->to_pixel(265, 155);
  const auto [c1, r1] = renderer_->to_pixel(335, 85);
  const std::size_t in_density =
      distinct(dens, 320, static_cast<int>(c0), static_cast<int>(r0), static_cast<int>(c1), static_cast<int>(r1));
  p.video.draw = sim::DrawMode::kPoints;
  const auto pts = render(p, fleet);
  ASSERT_FALSE(renderer_->drew_density());
  const std::size_t in_points =
      distinct(pts, 320, static_cast<int>(c0), static_cast<int>(r0), static_cast<int>(c1), static_cast<int>(r1));
  EXPECT_GE(in_density, 12u);
  EXPECT_LE(in_points, 2u);
  EXPECT_GT(in_density, 5 * in_points);
}

// video.draw = auto: points while agents at spacing r are a few pixels apart, the density field
// once they would be under about 2 px, with its colour bar in the legend.
TEST_F(RenderFrame, AutoDrawPicksDensityForSubPixelFleets) {
  auto p = wide_scene();
  const test::ToyFleet fleet = dense_and_sparse();
  render(p, fleet);  // r = 4 m at 0.8 px/m: 3.2 px apart
  EXPECT_FALSE(renderer_->drew_density());
  p.video.xmax = 1600;  // 0.2 px/m: r is 0.8 px
  p.video.ymax = 900;
  const auto rgba = render(p, fleet, /*overlay=*/true);
  EXPECT_TRUE(renderer_->drew_density());
  // The legend is the density colour bar: no mode swatches, the bar's ends drawn.
  const auto& s = renderer_->swatches();
  ASSERT_GE(s.size(), 2u);
  EXPECT_LE(color_distance(pixel(rgba, 320, s[s.size() - 2].col, s[s.size() - 2].row), render::ramp_color(0, false)),
            12);
  EXPECT_LE(color_distance(pixel(rgba, 320, s.back().col, s.back().row), render::ramp_color(1, false)), 12);
  for (const auto& w : s) EXPECT_NE(w.color, render::palette::kForage);
}

// Same frames for any thread count: 70,000 agents (the instance upload runs in parallel above
// 65,536), density and points, with the action camera.
TEST_F(RenderFrame, FramesAreTheSameForAnyThreadCount) {
  auto p = test::fixed_scene(320, 180);
  p.video.camera = sim::CameraMode::kAction;
  p.navigation.spacing = 4;
  test::ToyFleet fleet;
  for (int i = 0; i < 70000; ++i)
    fleet.add(0.37 * (i % 350), 0.41 * (i / 350), 0.001 * i, static_cast<std::uint8_t>(i % 2));
  fleet.extra.has_predator = true;
  fleet.extra.predator_x = 60;
  fleet.extra.predator_y = 40;
  fleet.extra.r_p = 12;
  auto frames = [&](int threads, sim::DrawMode draw) {
    omp_set_num_threads(threads);
    p.video.draw = draw;
    render::RenderOptions o = render::render_options(p);
    render::Renderer r(o, p.video);
    std::vector<std::uint8_t> all, rgba;
    for (int k = 0; k < 3; ++k) {
      fleet.extra.t = 0.3 * k;
      fleet.extra.predator_x = 60 + 3.0 * k;
      r.draw(fleet.view());
      r.read_pixels(rgba);
      all.insert(all.end(), rgba.begin(), rgba.end());
    }
    return all;
  };
  const int restore = omp_get_max_threads();
  for (sim::DrawMode d : {sim::DrawMode::kPoints, sim::DrawMode::kDensity}) {
    const auto one = frames(1, d), two = frames(2, d), four = frames(4, d);
    EXPECT_TRUE(one == two) << static_cast<int>(d);
    EXPECT_TRUE(one == four) << static_cast<int>(d);
  }
  omp_set_num_threads(restore);
}

TEST_F(RenderFrame, MismatchedColumnsAreAClearError) {
  const auto p = test::fixed_scene();
  test::ToyFleet fleet;
  fleet.add(1, 1, 0, 0);
  fleet.theta.clear();
  EXPECT_THROW(render(p, fleet), render::RenderError);
}

TEST_F(RenderFrame, BadEglDeviceChoiceIsOneClearError) {
  setenv(render::kEglDeviceEnv, "99", 1);
  try {
    render::EglContext ctx;
    unsetenv(render::kEglDeviceEnv);
    FAIL() << "device 99 should not exist";
  } catch (const render::RenderError& e) {
    unsetenv(render::kEglDeviceEnv);
    EXPECT_NE(std::string(e.what()).find("SHOAL_EGL_DEVICE"), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
  }
  // Mesa's surfaceless platform is the fallback; it must work where Mesa provides it.
  setenv(render::kEglDeviceEnv, "surfaceless", 1);
  try {
    render::EglContext surfaceless;
    unsetenv(render::kEglDeviceEnv);
    EXPECT_EQ(surfaceless.description(), "Mesa surfaceless platform");
  } catch (const render::RenderError& e) {
    unsetenv(render::kEglDeviceEnv);
    if (std::string(e.what()).find("unavailable") == std::string::npos) throw;
    GTEST_SKIP() << e.what();  // not Mesa (e.g. NVIDIA's EGL alone)
  }
}

TEST_F(RenderFrame, DrawsInTheContextTheGpuBackendComputesIn) {
  // One context computes and draws (gpu::shared_context): while the GPU backend holds it, the
  // renderer takes that very context, a desktop GL 4.3 core one, and draws in it.
  std::shared_ptr<gpu::GlContext> compute;
  try {
    compute = gpu::shared_context(gpu::ContextNeeds::kCompute);
  } catch (const gpu::GpuError& e) {
    GTEST_SKIP() << e.what();  // no fp64 here: the renderer alone is tested above
  }
  render::EglContext draw;
  EXPECT_EQ(&draw.gl(), compute.get());
  EXPECT_GE(draw.gl().version_number(), 43) << draw.gl().version();
  EXPECT_TRUE(draw.gl().core_profile()) << draw.gl().version();
  const auto p = test::fixed_scene();
  test::ToyFleet fleet;
  fleet.add(20, 20, 0.0, 0);
  const auto rgba = render(p, fleet);
  EXPECT_EQ(&renderer_->context().gl(), compute.get());
  EXPECT_EQ(at_world(rgba, 20, 20), render::palette::kForage);
  EXPECT_EQ(at_world(rgba, 50, 40), kBackground);
}

}  // namespace
}  // namespace shoal
