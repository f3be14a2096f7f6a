#pragma once
// Checkpoints: everything a run needs to continue bitwise as if it had never stopped (the fleet
// state, the simulation's counters, the neighbour lists, the run loop's accumulators and the
// byte lengths of the outputs), in one versioned, checksummed binary file. Format: docs/robustness.md.
#include <cstdint>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "kernels/unicycle.hpp"
#include "scene/scene.hpp"
#include "sim/fleet_state.hpp"
#include "sim/metrics.hpp"
#include "sim/simulation.hpp"

namespace shoal::sim {

/// A checkpoint that cannot be read or does not fit this build; the message names the file.
class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Format version written into every checkpoint; a reader refuses any other.
/// Version 2 (runs bound to their folder, docs/robustness.md): a run id and, per output, the SHA-256 of its bytes (or
/// of its frames, for agents.h5) at the checkpoint.
inline constexpr std::uint32_t kCheckpointVersion = 2;

/// File name of a run's checkpoint inside its output folder.
inline constexpr std::string_view kCheckpointName = "checkpoint.bin";

/// Where one output stood at a checkpoint: its length (bytes, or frames for agents.h5) and a
/// SHA-256 binding the checkpoint to exactly those contents (the file's first `length` bytes for
/// the CSVs; for agents.h5 the frame chain of io/trajectory_writer.hpp).
struct OutputState {
  std::string name;          ///< file name inside the folder
  std::uint64_t length = 0;  ///< bytes (CSV) or frames (HDF5)
  std::string sha256;        ///< 64 hex digits
  bool operator==(const OutputState&) const = default;
};

/// A fresh run id: 128 random bits as 32 hex digits (made when a run starts, kept by a resume).
std::string new_run_id();

/// What the run loop accumulates besides the simulation (the summary's figures), and what a
/// checkpoint records of the outputs.
struct RunTotals {
  double min_pair_dist = kInfinity;      ///< minimum so far, m (+inf before any pair)
  double min_predator_dist = kInfinity;  ///< minimum so far, m (+inf before any)
  std::int64_t max_components = 0;
  double reach_time = -1;  ///< first t with >= 90% of agents within reach, s; -1 = not yet
  StepMetrics last;        ///< metrics of the last step that computed them
  std::vector<std::vector<kernels::TrackingError>> samples;  ///< single-agent error samples taken so far
  std::vector<OutputState> outputs;                          ///< every output's length and SHA-256 at the checkpoint
  std::string run_id;                                        ///< the run's id (run.json, every checkpoint, agents.h5)
  double wall_seconds = 0;                                   ///< wall time spent so far, s (not part of the trajectory)

  /// Folds one step's metrics into the totals.
  void add(const StepMetrics& m);

  static constexpr double kInfinity = std::numeric_limits<double>::infinity();
};

/// A checkpoint read back and verified.
struct Checkpoint {
  std::string scene_text, scene_origin, scene_sha256;
  std::vector<std::string> overrides;
  std::string parameters;    ///< "key=value" lines of the resolved scene, to detect a changed schema
  std::string git_revision;  ///< build that wrote it
  std::string command_line;  ///< of the original run
  std::int64_t substep = 0;  ///< control substeps completed
  std::int64_t captures = 0;
  FleetState state;
  std::vector<std::int32_t> neighbors;
  std::vector<std::uint8_t> neighbor_counts;
  RunTotals progress;

  /// The scene, parsed again from the embedded text and overrides; throws CheckpointError if it no
  /// longer resolves to the same parameters in this build. A non-empty `backend` ("cpu", "gpu")
  /// continues on that backend (checkpoints are backend-independent).
  Scene scene(const std::filesystem::path& file, const std::string& backend = {}) const;
  /// The recorded length of an output (bytes or frames); throws CheckpointError if absent.
  std::uint64_t output(const std::filesystem::path& file, std::string_view name) const;
  /// The recorded length and SHA-256 of an output; throws CheckpointError if absent.
  const OutputState& output_state(const std::filesystem::path& file, std::string_view name) const;
};

/// The resolved parameters of a scene as "key=value" lines (every schema key, then the agents).
std::string parameter_lines(const Scene& scene);

/// Writes a checkpoint of `sim` and `progress` to `path` atomically (temporary name and rename).
/// Throws OutputError naming the file on a write error.
void write_checkpoint(const std::filesystem::path& path, const Simulation& sim, const RunTotals& totals,
                      const std::string& command_line);

/// Serialises a checkpoint to bytes (write_checkpoint writes exactly these).
std::string checkpoint_bytes(const Simulation& sim, const RunTotals& totals, const std::string& command_line);

/// Reads and verifies a checkpoint: magic, format version, checksum, every column present with
/// the size the scene implies. Throws CheckpointError with one line naming the file.
Checkpoint read_checkpoint(const std::filesystem::path& path);

/// Parses checkpoint bytes (read_checkpoint on a file's contents); `file` names it in messages.
Checkpoint parse_checkpoint(std::string_view bytes, const std::filesystem::path& file);

/// Puts a checkpoint into a freshly built simulation of its scene; throws CheckpointError when
/// the sizes do not match.
void restore_simulation(Simulation& sim, const Checkpoint& c, const std::filesystem::path& file);

}  // namespace shoal::sim
