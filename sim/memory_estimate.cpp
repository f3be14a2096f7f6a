#include "sim/memory_estimate.hpp"

#include <cmath>
#include <limits>

#include "sim/fleet_state.hpp"
#include "sim/navigator.hpp"

namespace shoal::sim {

std::uint64_t estimated_bytes_per_agent(const SceneParams& p) {
  // Measured, not guessed: one agent's FleetState columns, and the navigation scratch (neighbour
  // lists, diffusion, cell list) per agent of a small navigator, so a column added to either is
  // counted. Plus the metrics' union-find (8 B) and the trajectory writer's row buffers (24 B).
  FleetState one;
  one.resize(1, p.navigation.enabled);
  std::uint64_t b = one.bytes() + 32;
  if (p.navigation.enabled) {
    constexpr std::size_t kProbe = 1025;  // just above a power of two: the cell-list table is widest
    const Navigator nav(p, kProbe);
    b += (nav.bytes() + kProbe - 1) / kProbe;
  }
  return b;
}

std::uint64_t estimated_memory_bytes(const SceneParams& p) {
  const std::uint64_t n = p.fleet.layout == Layout::kList ? p.agents.size() : static_cast<std::uint64_t>(p.fleet.count);
  // Plus a fixed allowance for the program itself.
  return n * estimated_bytes_per_agent(p) + (64ull << 20);
}

std::uint64_t estimated_trajectory_bytes(const SceneParams& p) {
  if (!p.output.agents) return 0;
  const std::uint64_t n = p.fleet.layout == Layout::kList ? p.agents.size() : static_cast<std::uint64_t>(p.fleet.count);
  const double substeps = std::round(p.scene.duration / p.scene.dt) * static_cast<double>(p.scene.substeps);
  const double rows = (std::floor(substeps / static_cast<double>(p.output.every)) + 1.0) * static_cast<double>(n);
  // agents.csv: 17 fields, about 300 characters a row; agents.h5: 13 doubles and a byte, uncompressed.
  const double per_row = p.output.format == OutputFormat::kHdf5 ? 105.0 : 300.0;
  const double b = rows * per_row;
  return b >= 1.8e19 ? std::numeric_limits<std::uint64_t>::max() : static_cast<std::uint64_t>(b);
}

}  // namespace shoal::sim
