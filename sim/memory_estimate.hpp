#pragma once
// What a run of a scene will need, estimated before it starts (scene validation refuses a fleet
// too big for RAM; the run refuses outputs too big for the disk). The one place these are derived.
#include <cstdint>

#include "sim/scene.hpp"

namespace shoal::sim {

/// Bytes of memory a run of this scene needs, estimated from its agent count and N_max (the
/// state, the navigation scratch, the cell list and the metrics; checked against the real
/// Simulation::bytes() by a test).
std::uint64_t estimated_memory_bytes(const SceneParams& p);

/// Bytes per agent of that estimate (excluding the fixed allowance for the program).
std::uint64_t estimated_bytes_per_agent(const SceneParams& p);

/// Bytes the per-agent trajectory file (agents.csv or agents.h5, uncompressed) will need.
std::uint64_t estimated_trajectory_bytes(const SceneParams& p);

}  // namespace shoal::sim
