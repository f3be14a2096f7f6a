#pragma once
// The fused zero-order-hold control substeps on the GPU: kernels::zoh_substeps_reference_range as
// a compute shader (gpu/shaders/zoh_substeps.comp), bitwise the CPU kernel's results.
#include <cstddef>

#include "gpu/buffer.hpp"
#include "gpu/shader.hpp"
#include "kernels/integrate.hpp"

namespace shoal::gpu {

class GlContext;

/// Device columns of the substep kernel, grouped by binding: the plant (x, y, theta, cos, sin),
/// the reference (xd, yd, thetad, cos, sin), its drive (vd, wd, delta_x, delta_y), the inputs
/// (u1, u2, x3), the mode and flag bytes, and the first flagged substep.
struct ZohBuffers {
  std::size_t n = 0;
  ColumnBuffer plant, reference, drive, inputs, modes, flags, result;
  /// Shapes every buffer for n agents.
  void reshape(std::size_t agents);
  /// Bytes of device memory held.
  std::size_t bytes() const;
  /// Copies every column of v to the device (delta may be empty: zeros are uploaded).
  void upload(const kernels::ZohView& v);
  /// Copies the columns the kernel writes back into v (pose, headings, references, u1, u2, x3, flags).
  void download(const kernels::ZohView& v) const;
};

/// The compiled substep program. Needs a current GlContext for its whole life.
class ZohKernel {
 public:
  /// Compiles gpu/shaders/zoh_substeps.comp.
  explicit ZohKernel(GlContext& ctx);
  /// `substeps` substeps of p.h for every agent in b (as kernels::zoh_substeps on the CPU): returns
  /// the first flagged substep over all agents, or -1. Reads the result back (a sync point).
  /// Preconditions: p.law == kBackstepping; b uploaded.
  int run(const kernels::ControlParams& p, ZohBuffers& b, int substeps, bool resync, bool has_delta) const;
  /// Uploads v, runs, downloads: the CPU driver's signature, for tests and one-off calls.
  int operator()(const kernels::ControlParams& p, const kernels::ZohView& v, int substeps, bool resync);

  /// Invocations per work group.
  static constexpr unsigned kLocalSize = 128;

 private:
  ComputeProgram program_;
  ZohBuffers scratch_;
};

}  // namespace shoal::gpu
