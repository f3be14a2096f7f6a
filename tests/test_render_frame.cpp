// Pixels of rendered frames: agents light the expected pixels in their mode's colour, an empty
// scene is only background, the overlay is not empty, predator, rings, food, trails and links
// land where the geometry says. Runs on llvmpipe in CI.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "gpu/gl_context.hpp"
#include "gpu/gpu_error.hpp"
#include "kernels/types.hpp"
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
  fleet.add(20, 20, 0.0, 0);                      // forage, bottom left
  fleet.add(80, 30, std::numbers::pi / 2, 1);     // evade, bottom right
  fleet.add(50, 80, -std::numbers::pi / 4, 2);    // captured, top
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
        if (color_distance(pixel(rgba, 320, static_cast<int>(c) + dc, static_cast<int>(r) + dr), want) <= 8) return true;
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
      if (inside) bright += px.r > 150 && px.g > 150 && px.b > 150;  // glyph pixels are near white
      else outside += px != kBackground;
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
  fleet.add(50, 80, 0.0, 2);  // captured: grey whatever the colouring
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
  for (std::size_t i = 0; i < fleet.x.size(); ++i) EXPECT_GT(renderer_->to_pixel(fleet.x[i], fleet.y[i]).first, box.x1 + 4) << i;
  EXPECT_GT(renderer_->to_pixel(fleet.extra.predator_x - fleet.extra.r_p, 0).first, box.x1);
  // Below the box, in the strip, nothing but the background, whatever the camera frames.
  for (int r = box.y1 + 1; r < 450; ++r)
    for (int c = 0; c < box.x1; ++c) {
      ASSERT_EQ(pixel(rgba, 800, c, r), kBackground) << c << "," << r;
    }
  // One swatch per mode, predator and food, each drawn in its colour.
  const std::vector<render::Rgba8> want = {render::palette::kForage, render::palette::kEvade, render::palette::kCaptured,
                                           render::palette::kPredator, render::palette::kFood};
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
  EXPECT_NE(draw.gl().version().find("Core Profile"), std::string::npos) << draw.gl().version();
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
