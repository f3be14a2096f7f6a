#include "sim/memory_estimate.hpp"

#include <cmath>
#include <limits>

#include "core/input_file.hpp"
#include "sim/fleet_state.hpp"
#include "sim/navigator.hpp"
#include "sim/row_snapshot.hpp"

namespace shoal::sim {

std::uint64_t estimated_bytes_per_agent(const SceneParams& p) {
  // Measured, not guessed: one agent's FleetState columns, and the navigation scratch (neighbour
  // lists, diffusion, cell list) per agent of a small navigator, so a column added to either is
  // counted. Plus the metrics' union-find (8 B) and the trajectory writer's row buffers (24 B).
  FleetState one;
  one.resize(1, p.navigation.enabled);
  std::uint64_t b = one.bytes() + 32;
  // agents.h5 keeps one chunk row in memory: 4 frames of its per-agent datasets (13 doubles and a
  // byte) per agent once the fleet fills a 16384-agent chunk (smaller fleets fit in the fixed
  // allowance).
  constexpr std::size_t kFrameBytes = [] {
    std::size_t n = 0;
    for (const AgentColumn& c : kAgentColumns)
      if (c.source != RowSource::kStep && c.source != RowSource::kTime && c.source != RowSource::kId && !c.estimate)
        n += value_size(c.type);
    return n;
  }();
  if (p.output.agents && p.output.format == OutputFormat::kHdf5) b += 4 * kFrameBytes;
  // The row snapshot the output thread writes from (sim/row_snapshot.hpp): its plain columns and
  // the mode byte an agent, the estimates' doubles more with them.
  if (p.output.agents)
    b += RowSnapshot::kPlainColumns * 8 + 1 +
         (p.output.estimates ? (RowSnapshot::kColumns - RowSnapshot::kPlainColumns) * 8 : 0);
  if (p.navigation.enabled) {
    constexpr std::size_t kProbe = 1025;  // just above a power of two: the cell-list table is widest
    const Navigator nav(p, kProbe);
    b += (nav.bytes() + kProbe - 1) / kProbe;
  }
  return b;
}

std::uint64_t estimated_memory_bytes(const SceneParams& p) {
  const auto n = static_cast<std::uint64_t>(agent_count(p));
  // Plus a fixed allowance for the program itself.
  return n * estimated_bytes_per_agent(p) + (64ull << 20);
}

void check_sizes(const Scene& scene) {
  const SceneParams& p = scene.params;
  auto at_key = [&](std::initializer_list<std::string_view> keys) {
    return key_location(scene.where, scene.origin, keys);
  };
  const std::uint64_t need = estimated_memory_bytes(p);
  const std::uint64_t have = physical_memory_bytes();
  if (need > have)
    throw SceneError(at_key({"fleet.count", "agents", "navigation.n_max"}) + "the fleet needs about " +
                     std::to_string(need >> 20) + " MiB, more than this machine's " + std::to_string(have >> 20) +
                     " MiB");
  const std::uint64_t limit = address_space_limit_bytes();
  if (limit != 0 && need > limit)
    throw SceneError(at_key({"fleet.count", "agents", "navigation.n_max"}) + "the fleet needs about " +
                     std::to_string(need >> 20) + " MiB, more than the address-space limit (ulimit -v) of " +
                     std::to_string(limit >> 20) + " MiB");
  const auto n = static_cast<std::uint64_t>(agent_count(p));
  if (p.output.agents && p.output.format == OutputFormat::kCsv && n > static_cast<std::uint64_t>(p.output.agents_max))
    throw SceneError(at_key({"fleet.count", "agents", "output.agents_max", "output.format", "output.agents"}) +
                     "output.agents: the fleet has " + std::to_string(n) +
                     " agents, more than output.agents_max = " + std::to_string(p.output.agents_max) +
                     "; set output.format = \"hdf5\", output.agents = false or raise output.agents_max");
}

std::uint64_t estimated_trajectory_bytes(const SceneParams& p) {
  if (!p.output.agents) return 0;
  const auto n = static_cast<std::uint64_t>(agent_count(p));
  const double substeps = static_cast<double>(navigation_steps(p)) * static_cast<double>(p.scene.substeps);
  const double rows = (std::floor(substeps / static_cast<double>(p.output.every)) + 1.0) * static_cast<double>(n);
  // agents.csv: 17 fields, about 300 characters a row; agents.h5: 13 doubles and a byte, uncompressed.
  const double per_row = p.output.format == OutputFormat::kHdf5 ? 105.0 : 300.0;
  const double b = rows * per_row;
  return b >= 1.8e19 ? std::numeric_limits<std::uint64_t>::max() : static_cast<std::uint64_t>(b);
}

namespace {

std::uint64_t saturate(double b) {
  return b >= 1.8e19 ? std::numeric_limits<std::uint64_t>::max() : static_cast<std::uint64_t>(b);
}

}  // namespace

std::uint64_t OutputBytes::total() const {
  std::uint64_t t = 0;
  for (const std::uint64_t b : {trajectory, metrics, predator, checkpoint})
    t = b > std::numeric_limits<std::uint64_t>::max() - t ? std::numeric_limits<std::uint64_t>::max() : t + b;
  return t;
}

OutputBytes estimated_output_bytes(const SceneParams& p) {
  OutputBytes o;
  const auto n = static_cast<std::uint64_t>(agent_count(p));
  const auto steps = static_cast<double>(navigation_steps(p));
  o.trajectory = estimated_trajectory_bytes(p);
  o.metrics = saturate((steps + 1.0) * 300.0);
  if (p.predator.enabled) {
    const double rows =
        std::floor(steps * static_cast<double>(p.scene.substeps) / static_cast<double>(p.output.every)) + 1.0;
    o.predator = saturate(rows * 140.0);
  }
  o.checkpoint = saturate(2.0 * static_cast<double>(n) * static_cast<double>(estimated_bytes_per_agent(p)));
  return o;
}

}  // namespace shoal::sim
