#pragma once
// A density field for fleets whose agents are (nearly) sub-pixel: every live agent is splatted
// bilinearly into a grid of square cells over the frame, the grid is smoothed twice with a
// [1 2 1] / 4 kernel, and each cell's density, in agents per r^2 (1 = the desired spacing r of a
// lattice), is colour-mapped on the linear ramp. Serial in agent order, so a frame is the same
// for any thread count. The GL side draws the coloured grid as one texture.
#include <cstdint>
#include <span>
#include <vector>

#include "render/renderer.hpp"
#include "sim/frame.hpp"

namespace shoal::render {

/// Top of the density colour bar, agents per r^2 (an evading fleet packs to about 2-3).
inline constexpr double kDensityTop = 3.0;
/// Cells below this density (agents per r^2) are left transparent: the plane shows through.
inline constexpr double kDensityFloor = 0.03;
/// video.draw = auto draws the density field when agents at spacing r are closer than this on
/// screen, px, and goes back to points above kDensityLeavePx (hysteresis: no flicker at the edge).
inline constexpr double kDensityEnterPx = 2.0;
/// See kDensityEnterPx.
inline constexpr double kDensityLeavePx = 3.0;

/// Where the frame's pixels lie in the world (what the renderer's view and scale are).
struct PixelMap {
  int width = 0, height = 0;  ///< frame size, px
  double cx = 0, cy = 0;      ///< world point at the frame's centre, m
  double ppm = 1;             ///< pixels per metre
};

/// The density of one frame: cols x rows cells of cell_px x cell_px pixels from the top-left
/// corner, row 0 at the top.
struct DensityGrid {
  int cols = 0, rows = 0, cell_px = 1;
  std::vector<double> value;  ///< agents per r^2, cols * rows, row-major from the top
  double max = 0;             ///< largest value
  /// Value of cell (col, row).
  double at(int col, int row) const {
    return value[static_cast<std::size_t>(row) * static_cast<std::size_t>(cols) + static_cast<std::size_t>(col)];
  }
};

/// Cell side, px, for agents at spacing `spacing_px` on screen: about 3/4 of it, 2..16 px.
int density_cell_px(double spacing_px);

/// Splats the live (not captured) agents of `f` into cells of `cell_px` over the frame `m` and
/// smooths the grid; densities are agents per spacing^2 (spacing = r, m). The three steps below.
DensityGrid splat_density(const sim::FrameView& f, const PixelMap& m, int cell_px, double spacing);
/// The empty grid of cells of `cell_px` over the frame `m`.
DensityGrid density_grid_for(const PixelMap& m, int cell_px);
/// The live agents' weights per cell of g, in the fixed point of kernels/density_splat.hpp: exact
/// sums, so any order of adding them (a device's) gives the same. Row-major from the top.
std::vector<std::uint64_t> splat_sums(const sim::FrameView& f, const PixelMap& m, const DensityGrid& g);
/// The density field of g from its sums: agents per cell, smoothed twice, per spacing^2.
void finish_density(DensityGrid& g, std::span<const std::uint64_t> sums, const PixelMap& m, double spacing);

/// The colour of a cell of density `v` (agents per r^2): transparent (alpha 0) below
/// kDensityFloor, else ramp_color(v / kDensityTop) opaque.
Rgba8 density_color(double v);

/// Draws a DensityGrid as a texture over the frame (the caller's framebuffer, viewport and
/// scissor). Needs the GL context current while it lives.
class DensityLayer {
 public:
  /// Compiles the program and creates the texture and quad.
  DensityLayer();
  ~DensityLayer();
  DensityLayer(const DensityLayer&) = delete;
  DensityLayer& operator=(const DensityLayer&) = delete;
  /// Uploads the grid's colours and draws them, blended over what is there; frame size w x h px.
  void draw(const DensityGrid& g, int width, int height);

 private:
  unsigned program_ = 0, texture_ = 0, vao_ = 0, vbo_ = 0;
  int u_tex_ = -1;
  std::vector<Rgba8> texels_;
};

}  // namespace shoal::render
