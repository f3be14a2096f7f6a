#ifndef SHOAL_KERNELS_FLEET_SUMMARY_HPP
#define SHOAL_KERNELS_FLEET_SUMMARY_HPP
// What the video cameras read of the fleet at one instant (render/camera.cpp), one source for the
// host (sim/frame.cpp) and the device (gpu/shaders/fleet_summary.comp), in the common subset of
// C++ and GLSL of kernels/agent_math.hpp: agents per mode; the bounding box and the position sums
// of the live agents (not captured) and of all agents (a fleet with none live is framed whole);
// the box of the agents of interest to the action camera (live and evading, or live within the
// `near2` squared distance of the predator). Minima and maxima do not depend on the order they
// are taken in; the sums are, so both sides take them in blocks of kSummaryBlock agents in id
// order and join the blocks' partials in block order: the same bits on both backends.

#ifdef __cplusplus
#include <kernels/agent_math.hpp>
#define SHOAL_SUMMARY_INF (__builtin_inf())
namespace shoal::kernels {
#else
#define SHOAL_SUMMARY_INF packDouble2x32(uvec2(0u, 0x7ff00000u))
#endif

/// Agents a block of the summary sums in order.
const int kSummaryBlock = 256;

/// One block's (or the whole fleet's) summary. Counts are doubles (exact below 2^53). A box
/// starts empty: min +inf, max -inf (set by summary_start).
struct SummaryPart {
  double forage, evade, captured, other;      // agents per mode
  double live_x0, live_x1, live_y0, live_y1;  // box of the live agents
  double live_sx, live_sy;                    // their position sums
  double all_x0, all_x1, all_y0, all_y1;      // box of every agent
  double all_sx, all_sy;
  double int_x0, int_x1, int_y0, int_y1;  // box of the agents of interest
  double interest;                        // how many
};

/// std::min(a, b) and std::max(a, b) as the camera took them: b replaces a only when it compares
/// below (above), so a NaN position never enters a box.
SHOAL_FN double summary_min(double a, double b) { return b < a ? b : a; }
SHOAL_FN double summary_max(double a, double b) { return a < b ? b : a; }

SHOAL_FN void summary_start(SHOAL_OUT(SummaryPart) s) {
  SHOAL_PRECISE const double inf = SHOAL_SUMMARY_INF;
  s.forage = SHOAL_D(0.0), s.evade = SHOAL_D(0.0), s.captured = SHOAL_D(0.0), s.other = SHOAL_D(0.0);
  s.live_x0 = inf, s.live_x1 = -inf, s.live_y0 = inf, s.live_y1 = -inf;
  s.live_sx = SHOAL_D(0.0), s.live_sy = SHOAL_D(0.0);
  s.all_x0 = inf, s.all_x1 = -inf, s.all_y0 = inf, s.all_y1 = -inf;
  s.all_sx = SHOAL_D(0.0), s.all_sy = SHOAL_D(0.0);
  s.int_x0 = inf, s.int_x1 = -inf, s.int_y0 = inf, s.int_y1 = -inf;
  s.interest = SHOAL_D(0.0);
}

/// Adds one agent (mode: kernels::Mode as an int: 0 forage, 1 evade, 2 captured). `predator`:
/// whether there is one at (px, py).
SHOAL_FN void summary_add(SHOAL_INOUT(SummaryPart) s, double x, double y, int mode, int predator, double px, double py,
                          double near2) {
  if (mode == 0)
    s.forage += SHOAL_D(1.0);
  else if (mode == 1)
    s.evade += SHOAL_D(1.0);
  else if (mode == 2)
    s.captured += SHOAL_D(1.0);
  else
    s.other += SHOAL_D(1.0);
  s.all_x0 = summary_min(s.all_x0, x), s.all_x1 = summary_max(s.all_x1, x);
  s.all_y0 = summary_min(s.all_y0, y), s.all_y1 = summary_max(s.all_y1, y);
  s.all_sx += x, s.all_sy += y;
  if (mode == 2) return;
  s.live_x0 = summary_min(s.live_x0, x), s.live_x1 = summary_max(s.live_x1, x);
  s.live_y0 = summary_min(s.live_y0, y), s.live_y1 = summary_max(s.live_y1, y);
  s.live_sx += x, s.live_sy += y;
  if (predator == 0) return;
  SHOAL_PRECISE double dx = x - px;
  SHOAL_PRECISE double dy = y - py;
  SHOAL_PRECISE double d2 = dx * dx + dy * dy;
  if (mode != 1 && !(d2 <= near2)) return;
  s.int_x0 = summary_min(s.int_x0, x), s.int_x1 = summary_max(s.int_x1, x);
  s.int_y0 = summary_min(s.int_y0, y), s.int_y1 = summary_max(s.int_y1, y);
  s.interest += SHOAL_D(1.0);
}

/// Joins block b into the running summary s (blocks in order).
SHOAL_FN void summary_join(SHOAL_INOUT(SummaryPart) s, SHOAL_IN(SummaryPart) b) {
  s.forage += b.forage, s.evade += b.evade, s.captured += b.captured, s.other += b.other;
  s.live_x0 = summary_min(s.live_x0, b.live_x0), s.live_x1 = summary_max(s.live_x1, b.live_x1);
  s.live_y0 = summary_min(s.live_y0, b.live_y0), s.live_y1 = summary_max(s.live_y1, b.live_y1);
  s.live_sx += b.live_sx, s.live_sy += b.live_sy;
  s.all_x0 = summary_min(s.all_x0, b.all_x0), s.all_x1 = summary_max(s.all_x1, b.all_x1);
  s.all_y0 = summary_min(s.all_y0, b.all_y0), s.all_y1 = summary_max(s.all_y1, b.all_y1);
  s.all_sx += b.all_sx, s.all_sy += b.all_sy;
  s.int_x0 = summary_min(s.int_x0, b.int_x0), s.int_x1 = summary_max(s.int_x1, b.int_x1);
  s.int_y0 = summary_min(s.int_y0, b.int_y0), s.int_y1 = summary_max(s.int_y1, b.int_y1);
  s.interest += b.interest;
}

#ifdef __cplusplus
}  // namespace shoal::kernels
#endif

#endif  // SHOAL_KERNELS_FLEET_SUMMARY_HPP
