#pragma once
// A 64-bit fingerprint of the whole fleet state, for determinism checks and pinned hashes.
#include <cstdint>

#include "sim/fleet_state.hpp"

namespace shoal::sim {

/// FNV-1a over the bytes of every column (in a fixed order) and of the predator.
std::uint64_t state_hash(const FleetState& s);

}  // namespace shoal::sim
