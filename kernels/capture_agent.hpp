#ifndef SHOAL_KERNELS_CAPTURE_AGENT_HPP
#define SHOAL_KERNELS_CAPTURE_AGENT_HPP
// The predator's capture rule for one agent (docs/model.md, the predator (4.34)), one source for
// the CPU (sim::capture_agents, which the CPU navigator and the MPI domains call) and the GPU
// (gpu/shaders/captures.comp), in the common subset of C++ and GLSL of kernels/agent_math.hpp
// (its macros; no pointers, the outputs through SHOAL_INOUT). What stays per language is which
// agents are offered: the CPU visits the cell list's window around the predator
// (kernels::for_each_within), the GPU every agent with this step's active byte set; both offer
// exactly the active agents and compute d2 = dx*dx + dy*dy with (dx, dy) = (x - qx, y - qy), no
// contraction, so the same agents are caught on both.

#ifdef __cplusplus
#include <kernels/agent_math.hpp>
#include <kernels/types.hpp>
namespace shoal::kernels {
#endif

/// The mode of an agent a capture removes from the loop (kernels::Mode::kCaptured).
const int kCaptureMode = 2;

/// One active agent at squared distance d2 (m^2) from the predator, r2 = capture_radius^2: in
/// reach when d2 <= r2 (NaN never is; for_each_within's own test, so on the CPU it always holds).
/// An agent in reach is caught once: a caught_mark of 0 becomes 1 and the call returns 1 (a new
/// capture), a caught agent keeps its mark and counts 0 again; with remove != 0
/// (predator.remove_captured) its agent_mode becomes kCaptureMode. Out of reach nothing changes (0).
SHOAL_FN int capture_agent(double d2, double r2, int remove, SHOAL_INOUT(int) caught_mark,
                           SHOAL_INOUT(int) agent_mode) {
  if (!(d2 <= r2)) return 0;
  if (remove != 0) agent_mode = kCaptureMode;
  if (caught_mark != 0) return 0;
  caught_mark = 1;
  return 1;
}

#ifdef __cplusplus
static_assert(kCaptureMode == static_cast<int>(Mode::kCaptured), "the GPU writes this byte as the mode");
}  // namespace shoal::kernels
#endif

#endif  // SHOAL_KERNELS_CAPTURE_AGENT_HPP
