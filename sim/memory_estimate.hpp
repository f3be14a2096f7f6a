#pragma once
// What a run of a scene will need, estimated before it starts (scene validation refuses a fleet
// too big for RAM; the run refuses outputs too big for the disk). The one place these are derived.
#include <cstdint>

#include "scene/scene.hpp"

namespace shoal::sim {

/// Bytes of memory a run of this scene needs, estimated from its agent count and N_max (the
/// state, the navigation scratch, the cell list and the metrics; checked against the real
/// Simulation::bytes() by a test).
std::uint64_t estimated_memory_bytes(const SceneParams& p);

/// The size checks of validation, made after the scene is loaded (the scene layer cannot size the
/// state it does not know): a fleet that needs more memory than this machine has or than the
/// address-space limit (ulimit -v) allows, then an agents.csv of more than output.agents_max
/// agents. Throws SceneError citing the first given of the keys involved. Everything that loads a
/// scene to run or validate it calls this after load_scene / parse_scene.
void check_sizes(const Scene& scene);

/// Bytes per agent of that estimate (excluding the fixed allowance for the program).
std::uint64_t estimated_bytes_per_agent(const SceneParams& p);

/// Bytes the per-agent trajectory file (agents.csv or agents.h5, uncompressed) will need.
std::uint64_t estimated_trajectory_bytes(const SceneParams& p);

/// Bytes every output of a run will need on disk, each counted: a 1e9-step run's metrics.csv alone
/// would need 200 GB, which a check of the trajectory alone would miss.
struct OutputBytes {
  std::uint64_t trajectory = 0;  ///< agents.csv or agents.h5 (estimated_trajectory_bytes)
  std::uint64_t metrics = 0;     ///< metrics.csv: one row of about 300 characters per navigation step
  std::uint64_t predator = 0;    ///< predator.csv: a row of about 140 characters with every trajectory row
  std::uint64_t checkpoint = 0;  ///< checkpoint.bin, twice (the new one is written before the old goes)
  /// All of them (saturating).
  std::uint64_t total() const;
};

/// The disk a run of this scene needs, output by output (the video, written by the renderer, is
/// not counted).
OutputBytes estimated_output_bytes(const SceneParams& p);

}  // namespace shoal::sim
