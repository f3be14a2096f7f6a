#pragma once
// Per-agent trajectories: agents.csv for small runs, agents.h5 (HDF5, chunked and compressed) for
// big ones, chosen by output.format. Both are written under a .partial name and renamed when
// complete, can be cut back to an earlier frame (numerical guard) and continued (resume).
// Layouts: docs/robustness.md; their columns: the output schema (sim/output_schema.hpp).
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "core/sha256.hpp"
#include "scene/scene.hpp"

namespace shoal::sim {

struct RowSnapshot;

/// Writes one frame (every agent at one instant) at a time.
class TrajectoryWriter {
 public:
  virtual ~TrajectoryWriter() = default;
  /// Appends one instant (on the output thread). Throws OutputError naming the file.
  virtual void write(const RowSnapshot& rows) = 0;
  /// Where the file is now: bytes (CSV) or frames (HDF5); what a checkpoint records.
  virtual std::uint64_t position() const = 0;
  /// Cuts the file back to an earlier position().
  virtual void truncate(std::uint64_t position) = 0;
  /// Makes everything written so far durable enough for a checkpoint to refer to it.
  virtual void sync() = 0;
  /// Completes the file and renames it into place.
  virtual void commit() = 0;
  /// A failed run leaves the .partial file for a resume (a checkpoint refers to it).
  virtual void keep_partial_on_discard() = 0;
  /// File name inside the output folder ("agents.csv" or "agents.h5").
  virtual std::string name() const = 0;
  /// What binds a checkpoint to the file's contents so far (64 hex digits): the SHA-256 of
  /// agents.csv's bytes; for agents.h5 the frame chain (see verify_hdf5_trajectory).
  virtual std::string digest() = 0;
};

/// What a resume verified of the trajectory file before anything in the folder was touched.
struct TrajectoryResume {
  std::uint64_t position = 0;    ///< bytes (CSV) or frames (HDF5) the checkpoint recorded
  std::optional<Sha256> prefix;  ///< agents.csv: the SHA-256 context of those bytes
  std::string chain;             ///< agents.h5: the frame chain at `position` (hex)
  /// agents.h5 under its .partial name: the writer died without closing it (a hard kill), so its
  /// metadata is not trusted for writing; the verified frames are copied into a fresh file.
  bool rebuild = false;
};

/// Checks agents.h5 at `file` against a checkpoint without changing anything: every dataset's
/// shape (`agents` wide, at least `frames` long), the run id attribute, and the frame chain of
/// its first `frames` frames (c0 = SHA-256("shoal agents.h5 frames"), c(k+1) = SHA-256(c(k), t,
/// step, then frame k of x ... ztheta and mode as stored, then wf_x ... wp_y when `estimates`), hex). The HDF5 reads
/// run in a child process: a file whose metadata a hard kill left inconsistent can crash the library, never shoal.
/// Returns the chain; throws CheckpointError (one line naming the file) on any difference.
std::string verify_hdf5_trajectory(const std::filesystem::path& file, std::size_t agents, std::uint64_t frames,
                                   const std::string& run_id, const std::string& chain, bool estimates);

/// File name output.format implies ("agents.csv" or "agents.h5").
std::string trajectory_file_name(const SceneParams& p);

/// Opens the trajectory writer the scene asks for in `dir` for run `run_id` (the scene outlives
/// it: agents.h5 records it); with `resume`, continues the file of an earlier run cut back to the
/// verified position. Throws OutputError naming the file.
std::unique_ptr<TrajectoryWriter> make_trajectory_writer(const Scene& scene, std::size_t agents,
                                                         const std::filesystem::path& dir,
                                                         const TrajectoryResume* resume, const std::string& run_id);

}  // namespace shoal::sim
