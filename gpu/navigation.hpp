#pragma once
// The fish-prey navigation of a step on the GPU (gpu/shaders/navigation.comp), with the small
// kernels around it: the active bytes from the modes, the predator-velocity estimate (4.33) and
// the predator's captures. Each is bitwise its CPU counterpart (kernels/navigation.cpp,
// sim/navigator.cpp).
#include <cstddef>
#include <cstdint>

#include "gpu/buffer.hpp"
#include "gpu/shader.hpp"
#include "kernels/navigation.hpp"

namespace shoal::gpu {

class GlContext;
struct ZohBuffers;
struct DiffusionBuffers;
struct GridBuffers;
struct NeighborBuffers;

/// Device columns only the navigation uses: vp_x, vp_y (4.33) and the evasion anchors
/// evade_x0, evade_y0 in `nav`; the previous predator estimate; the caught bytes; a counter.
struct NavigationBuffers {
  std::size_t n = 0;
  ColumnBuffer nav, wp_prev, caught, counter;
  /// Shapes every buffer for n agents.
  void reshape(std::size_t agents);
  /// Bytes of device memory held.
  std::size_t bytes() const { return nav.bytes() + wp_prev.bytes() + caught.bytes() + counter.bytes(); }
};

/// What the navigation kernel reads and writes, as device buffers: the substep kernel's columns
/// (pose, reference, drive, modes, flags), the three diffusions' estimates (food w^f, predator
/// w^p, group v^g with the velocities v), the navigation columns, the rows and the cell list.
struct NavigationDevice {
  ZohBuffers& zoh;
  const DiffusionBuffers& food;
  const DiffusionBuffers& pred;
  DiffusionBuffers& group;
  NavigationBuffers& nav;
  const NeighborBuffers& rows;
  const GridBuffers& grid;
};

/// Shader storage blocks navigation.comp binds (GL 4.3 promises 8 per compute shader; Mesa and
/// NVIDIA give 16 or more).
inline constexpr int kNavigationStorageBlocks = 15;
/// Throws GpuError (one line naming the renderer and the limit) when the context cannot run the
/// navigation kernel; the GPU preflight calls it before a run with navigation starts.
void check_navigation_limits(GlContext& ctx);

/// The compiled programs. Need a current GlContext for their whole life.
class NavigationKernels {
 public:
  /// Compiles navigation.comp, active.comp, predator_velocity.comp and captures.comp.
  explicit NavigationKernels(GlContext& ctx);
  /// active byte i = mode i != kCaptured, for n agents (a 4-byte column of packed bytes).
  void active(const ColumnBuffer& modes, std::size_t n, ColumnBuffer& active) const;
  /// nav columns 0, 1 = (w^p - w^p_prev) * inv_dt (4.33).
  void predator_velocity(double inv_dt, const DiffusionBuffers& pred, NavigationBuffers& b) const;
  /// kernels::navigation over every agent (p.predator_theta included).
  void navigate(const kernels::NavigationParams& p, const NavigationDevice& d) const;
  /// The captures of a predator at (qx, qy): every active agent within `radius` is caught (and
  /// removed when `remove`); returns how many were caught for the first time (a readback).
  std::int64_t captures(const ZohBuffers& zoh, const ColumnBuffer& active, NavigationBuffers& b, double qx, double qy,
                        double radius, bool remove) const;

  /// Invocations per work group.
  static constexpr unsigned kLocalSize = 128;

 private:
  ComputeProgram navigation_, active_, predator_velocity_, captures_;
};

}  // namespace shoal::gpu
