#include "render/colors.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "kernels/types.hpp"
#include "render/density.hpp"
#include "render/render_error.hpp"

namespace shoal::render {

namespace {

std::string format(const char* fmt, auto... args) {
  char buf[256];
  std::snprintf(buf, sizeof buf, fmt, args...);
  return buf;
}

}  // namespace

Rgba8 mode_color(std::uint8_t m) {
  switch (m) {
    case static_cast<std::uint8_t>(kernels::Mode::kForage):
      return palette::kForage;
    case static_cast<std::uint8_t>(kernels::Mode::kEvade):
      return palette::kEvade;
    case static_cast<std::uint8_t>(kernels::Mode::kCaptured):
      return palette::kCaptured;
    default:
      return palette::kUnknown;
  }
}

std::array<std::uint32_t, 4> packed_mode_colors() {
  const auto rgba = [](Rgba8 c) {
    return static_cast<std::uint32_t>(c.r) | static_cast<std::uint32_t>(c.g) << 8 |
           static_cast<std::uint32_t>(c.b) << 16 | static_cast<std::uint32_t>(c.a) << 24;
  };
  return {rgba(mode_color(0)), rgba(mode_color(1)), rgba(mode_color(2)), rgba(palette::kUnknown)};
}

ColorBy parse_color_by(const std::string& name) {
  if (name == "mode") return ColorBy::kMode;
  if (name == "speed") return ColorBy::kSpeed;
  if (name == "tracking_error") return ColorBy::kTrackingError;
  if (name == "heading") return ColorBy::kHeading;
  if (name == "food_estimate_error") return ColorBy::kFoodEstimateError;
  if (name == "predator_estimate_error") return ColorBy::kPredatorEstimateError;
  throw RenderError(
      "video.color_by = '" + name +
      "' is not one of mode, speed, tracking_error, heading, food_estimate_error, predator_estimate_error");
}

Rgba8 ramp_color(double s, bool cyclic) {
  // Linear: five stops of viridis (dark blue-violet to yellow), readable on the dark plane.
  // Cyclic (heading): red, yellow, green, cyan, blue, magenta and back, so -pi and pi meet.
  static constexpr std::uint8_t kLinear[5][3] = {
      {68, 1, 84}, {59, 82, 139}, {33, 145, 140}, {94, 201, 98}, {253, 231, 37}};
  static constexpr std::uint8_t kCyclic[7][3] = {{230, 60, 60},  {230, 200, 50}, {80, 200, 80}, {60, 200, 220},
                                                 {70, 100, 235}, {210, 80, 210}, {230, 60, 60}};
  if (!std::isfinite(s)) s = 0;
  s = std::clamp(s, 0.0, 1.0);
  const int stops = cyclic ? 7 : 5;
  const double at = s * (stops - 1);
  const int k = std::min(static_cast<int>(at), stops - 2);
  const double w = at - k;
  const auto& a = cyclic ? kCyclic[k] : kLinear[k];
  const auto& b = cyclic ? kCyclic[k + 1] : kLinear[k + 1];
  auto mix = [w](std::uint8_t x, std::uint8_t y) { return static_cast<std::uint8_t>(std::lround(x + w * (y - x))); };
  return {mix(a[0], b[0]), mix(a[1], b[1]), mix(a[2], b[2]), 255};
}

double estimate_error_top(const sim::SceneParams& p, ColorBy by) {
  return by == ColorBy::kPredatorEstimateError ? p.navigation.r_p : 0.25 * p.navigation.spacing;
}

double color_bar_top(const sim::SceneParams& p, ColorBy by) {
  // Bar tops: the fastest an agent is asked to go (forage or evade) plus a margin; one spacing r
  // for the tracking error; for an estimate error estimate_error_top.
  switch (by) {
    case ColorBy::kSpeed:
      return 1.25 * std::max(p.navigation.v_max, p.evasion.speed);
    case ColorBy::kFoodEstimateError:
    case ColorBy::kPredatorEstimateError:
      return estimate_error_top(p, by);
    default:
      return p.navigation.spacing;
  }
}

Rgba8 agent_color(ColorBy by, double value_max, const sim::FrameView& f, std::size_t i) {
  const std::uint8_t m = f.mode.empty() ? 0 : f.mode[i];
  // Captured agents stay grey whatever the colouring: out of the game.
  if (by == ColorBy::kMode || m == static_cast<std::uint8_t>(kernels::Mode::kCaptured)) return mode_color(m);
  switch (by) {
    case ColorBy::kSpeed:
      if (f.u1.size() == f.x.size()) return ramp_color(std::fabs(f.u1[i]) / value_max, false);
      break;
    case ColorBy::kTrackingError:
      if (f.xd.size() == f.x.size() && f.yd.size() == f.x.size())
        return ramp_color(std::hypot(f.xd[i] - f.x[i], f.yd[i] - f.y[i]) / value_max, false);
      break;
    case ColorBy::kHeading: {
      const double th = std::remainder(f.theta[i], 2.0 * std::numbers::pi);  // [-pi, pi]
      return ramp_color((th + std::numbers::pi) / (2.0 * std::numbers::pi), true);
    }
    case ColorBy::kFoodEstimateError:
      if (f.has_food && f.wf_x.size() == f.x.size() && f.wf_y.size() == f.x.size())
        return ramp_color(std::hypot(f.wf_x[i] - f.food_x, f.wf_y[i] - f.food_y) / value_max, false);
      break;
    case ColorBy::kPredatorEstimateError:
      if (f.has_predator && f.wp_x.size() == f.x.size() && f.wp_y.size() == f.x.size())
        return ramp_color(std::hypot(f.wp_x[i] - f.predator_x, f.wp_y[i] - f.predator_y) / value_max, false);
      break;
    case ColorBy::kMode:
      break;
  }
  return mode_color(m);
}

std::vector<std::string> color_legend(ColorBy by, double value_max, bool density) {
  std::vector<std::string> lines;
  if (density) {
    lines.push_back("colour: density, agents per r^2");
    lines.emplace_back();  // the colour bar
    lines.push_back(format("0  ...  %.3g  (1 = spacing r)", kDensityTop));
  } else {
    switch (by) {
      case ColorBy::kMode:
        break;
      case ColorBy::kSpeed:
        lines.push_back("colour: speed u1");
        break;
      case ColorBy::kTrackingError:
        lines.push_back("colour: tracking error |(zx, zy)|");
        break;
      case ColorBy::kHeading:
        lines.push_back("colour: heading");
        break;
      case ColorBy::kFoodEstimateError:
        lines.push_back("colour: food estimate error |w^f - food|");
        break;
      case ColorBy::kPredatorEstimateError:
        lines.push_back("colour: predator estimate error |w^p - predator|");
        break;
    }
    if (by != ColorBy::kMode) {
      lines.emplace_back();  // the colour bar
      if (by == ColorBy::kHeading)
        lines.push_back("-180 deg      0      180 deg");
      else
        lines.push_back(format("0  ...  %.3g %s", value_max, by == ColorBy::kSpeed ? "m/s" : "m"));
    }
  }
  return lines;
}

}  // namespace shoal::render
