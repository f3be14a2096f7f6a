#pragma once
// Adapt-then-combine diffusion (4.4) on the GPU: kernels::adapt_range and kernels::combine_range as
// compute shaders (gpu/shaders/adapt.comp, combine.comp), bitwise the CPU kernels' results.
#include <cstddef>

#include "gpu/buffer.hpp"
#include "gpu/shader.hpp"
#include "kernels/diffusion.hpp"

namespace shoal::gpu {

class GlContext;

/// Device columns of one estimate's diffusion: positions (x, y), the estimate (wx, wy), the
/// intermediate psi (psi_x, psi_y), the active bytes, the neighbour rows and their counts; for
/// the group velocity (4.23), `estimate` holds v^g and `velocity` the own velocities v.
struct DiffusionBuffers {
  std::size_t n = 0, n_max = 0;
  ColumnBuffer position, estimate, psi, active, rows, counts, velocity;
  /// Shapes every buffer for n agents and rows of n_max. `own_inputs` false: positions, active
  /// bytes and rows come from elsewhere (DiffusionInputs), so only the estimate, psi and the
  /// velocities are allocated.
  void reshape(std::size_t agents, std::size_t row_length, bool own_inputs = true);
  /// Bytes of device memory held.
  std::size_t bytes() const {
    return position.bytes() + estimate.bytes() + psi.bytes() + active.bytes() + rows.bytes() + counts.bytes() +
           velocity.bytes();
  }
};

/// What adapt and combine read that other kernels hold too (the cell list's positions and active
/// bytes, the kNN rows): bound in place of the DiffusionBuffers' own, with no copy.
struct DiffusionInputs {
  const ColumnBuffer& position;  ///< x, y by agent
  const ColumnBuffer& active;    ///< active bytes
  const ColumnBuffer& rows;      ///< n_max ids per agent
  const ColumnBuffer& counts;    ///< count bytes
  std::size_t n_max;
  /// b's own inputs.
  static DiffusionInputs of(const DiffusionBuffers& b) { return {b.position, b.active, b.rows, b.counts, b.n_max}; }
};

/// The compiled adapt, combine and group-adapt programs. Need a current GlContext for their whole life.
class DiffusionKernels {
 public:
  /// Compiles gpu/shaders/adapt.comp, combine.comp and group_adapt.comp.
  explicit DiffusionKernels(GlContext& ctx);
  /// psi from (x, w) for every agent, as kernels::adapt on the CPU, reading positions and active
  /// bytes from `in`. Precondition: b and in uploaded.
  void adapt(const kernels::SensingParams& p, DiffusionBuffers& b, const DiffusionInputs& in) const;
  void adapt(const kernels::SensingParams& p, DiffusionBuffers& b) const { adapt(p, b, DiffusionInputs::of(b)); }
  /// w from psi and the rows of `in`, as kernels::combine on the CPU. Precondition: b and in uploaded.
  void combine(kernels::Weights w, DiffusionBuffers& b, const DiffusionInputs& in) const;
  void combine(kernels::Weights w, DiffusionBuffers& b) const { combine(w, b, DiffusionInputs::of(b)); }
  /// psi from (v^g, v) for every agent, as kernels::group_adapt (4.23). Precondition: b uploaded.
  void group_adapt(double mu_v, DiffusionBuffers& b) const;
  /// Uploads v, runs group_adapt, downloads psi: the CPU driver's signature, for tests.
  void operator()(double mu_v, const kernels::GroupAdaptView& v);
  /// Uploads v, runs adapt, downloads psi: the CPU driver's signature, for tests.
  void operator()(const kernels::SensingParams& p, const kernels::AdaptView& v);
  /// Uploads v, runs combine, downloads w: the CPU driver's signature, for tests.
  void operator()(kernels::Weights w, const kernels::CombineView& v);

  /// Invocations per work group.
  static constexpr unsigned kLocalSize = 128;

 private:
  ComputeProgram adapt_, combine_, group_adapt_;
  DiffusionBuffers scratch_;
};

}  // namespace shoal::gpu
