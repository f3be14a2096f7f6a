#pragma once
// How a frame is coloured (docs/rendering.md): the palette of modes and markers, the colour
// ramps (a viridis-like linear one, a cyclic one for the heading), what each video.color_by maps
// an agent to and where its colour bar tops out, and the overlay lines that name the colouring.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "scene/scene.hpp"
#include "sim/frame.hpp"

namespace shoal::render {

/// An 8-bit RGBA colour.
struct Rgba8 {
  std::uint8_t r = 0, g = 0, b = 0, a = 255;
  /// Equality, for tests.
  friend bool operator==(const Rgba8&, const Rgba8&) = default;
};

/// The colours of a frame (tests check pixels against these).
namespace palette {
inline constexpr Rgba8 kBackground{16, 20, 28, 255};   ///< the plane
inline constexpr Rgba8 kForage{70, 160, 255, 255};     ///< kernels::Mode::kForage
inline constexpr Rgba8 kEvade{255, 165, 30, 255};      ///< kernels::Mode::kEvade
inline constexpr Rgba8 kCaptured{130, 130, 130, 255};  ///< kernels::Mode::kCaptured
inline constexpr Rgba8 kUnknown{255, 0, 255, 255};     ///< any other mode byte
inline constexpr Rgba8 kPredator{240, 40, 40, 255};    ///< the predator's triangle
inline constexpr Rgba8 kRingInner{240, 70, 70, 255};   ///< circle of radius r_p about the predator
inline constexpr Rgba8 kRingOuter{170, 80, 120, 255};  ///< circle of radius 2 r_p
inline constexpr Rgba8 kFood{80, 220, 100, 255};       ///< the food disc
inline constexpr Rgba8 kLink{90, 110, 150, 160};       ///< neighbour links (blended)
}  // namespace palette

/// What colours the agents (video.color_by).
using sim::ColorBy;

/// Parses video.color_by; throws RenderError for anything else.
ColorBy parse_color_by(const std::string& name);

/// The colour bar's colour at s in [0, 1] (a viridis-like ramp; heading uses a cyclic one).
Rgba8 ramp_color(double s, bool cyclic);

/// The colour of mode byte `m` (kernels::Mode; kUnknown for any other byte).
Rgba8 mode_color(std::uint8_t m);

/// The colours of modes 0, 1, 2 and of any other byte, packed R | G << 8 | B << 16 | A << 24: what
/// a device colours agents by mode with (sim::DeviceAgents::write_instances).
std::array<std::uint32_t, 4> packed_mode_colors();

/// Top of an estimate-error colour bar, m [choice]: r / 4 for the food estimate (1 m at r = 4 m;
/// predator_q1_49's food errors are 0.10 m median, 0.63 m at the 90th percentile), r_p for the
/// predator estimate (the evasion radius; that run's are 6 m median, 10 m at the 90th, the
/// estimate lagging a moving predator).
double estimate_error_top(const sim::SceneParams& p, ColorBy by);

/// Top of the colour bar of colouring `by` for scene p (RenderOptions::value_max): the fastest an
/// agent is asked to go (forage or evade) plus a margin, m/s; the estimate errors' tops
/// (estimate_error_top); one spacing r, m, otherwise (the tracking error).
double color_bar_top(const sim::SceneParams& p, ColorBy by);

/// The colour agent i of `f` is drawn in when coloured by `by` with bar top `value_max`: its mode's
/// colour by mode, for a captured agent, and where the frame lacks the columns the colouring reads.
Rgba8 agent_color(ColorBy by, double value_max, const sim::FrameView& f, std::size_t i);

/// The overlay lines that name the colouring and carry its colour bar (an empty line, where the
/// bar is drawn) and the bar's values; none by mode. `density`: the density field's instead.
std::vector<std::string> color_legend(ColorBy by, double value_max, bool density);

}  // namespace shoal::render
