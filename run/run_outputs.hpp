#pragma once
// The files a run writes as it goes: agents.csv or agents.h5, predator.csv and metrics.csv. One
// object opens them (or reopens an interrupted run's, cut back to its checkpoint), writes rows,
// marks where each stands at a step boundary, cuts back to a mark when a step fails, reports
// lengths for checkpoints and renames everything into place at the end. Rows are formatted and
// written on an output thread (io/output_worker.hpp) from snapshots (sim/row_snapshot.hpp), so
// the run steps on meanwhile; everything that needs the files as they stand waits for it.
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/output.hpp"
#include "io/checkpoint.hpp"
#include "io/output_worker.hpp"
#include "io/trajectory_writer.hpp"
#include "scene/scene.hpp"
#include "sim/metrics.hpp"

namespace shoal::sim {

class Backend;
struct Checkpoint;

/// A file a run wrote, as run.json lists it.
struct OutputFile {
  std::filesystem::path path;  ///< where it is
  std::string role;            ///< trajectory, metrics, predator, video, frame, plot
};

/// A checkpoint with what check_resume_folder verified of its folder before anything in it was
/// touched: the only way a run continues a folder (RunOptions::resume, RunOutputs).
struct VerifiedResume {
  const Checkpoint* checkpoint = nullptr;   ///< the checkpoint read from the folder (outlives this)
  TrajectoryResume trajectory;              ///< agents.csv / agents.h5, when the scene writes one
  std::optional<Sha256> predator, metrics;  ///< SHA-256 contexts of the recorded prefixes
};

/// Checks, before anything in `dir` is touched, that checkpoint `c` belongs to this folder's
/// outputs (docs/robustness.md, "Checkpoint and resume"): run.json's run id (when there is one) is the
/// checkpoint's, and every output it records is there once (X or X.partial), a regular file, at
/// least as long as recorded, and its first `length` bytes (frames, for agents.h5: read in a
/// child process, see verify_hdf5_trajectory) hash to what the checkpoint recorded. Throws
/// CheckpointError, one line naming the file and what differs; the folder is left as found.
VerifiedResume check_resume_folder(const Scene& scene, const std::filesystem::path& dir, const Checkpoint& c);

/// The run's row outputs.
class RunOutputs {
 public:
  /// Where every output stands (bytes, or frames for HDF5).
  using Lengths = std::vector<std::pair<std::string, std::uint64_t>>;
  /// A point in the sequence of rows handed in (what a failing step is cut back to).
  struct Mark {
    std::uint64_t jobs = 0;  ///< output jobs handed in before it
  };

  /// Opens the outputs the scene asks for in `dir` for run `run_id`, whose rows are snapshots of
  /// `rows_from` (which outlives this); with `resume`, continues its files cut back to the lengths
  /// its checkpoint recorded. Throws OutputError (or CheckpointError) naming the file.
  RunOutputs(const Scene& scene, const std::filesystem::path& dir, const VerifiedResume* resume,
             const std::string& run_id, Backend& rows_from);
  /// Completes the snapshot the output thread may still wait on, then waits for the output thread
  /// (an error of its is dropped: the run is failing already).
  ~RunOutputs();
  RunOutputs(RunOutputs&&) = delete;

  /// True when rows (agents or predator) are written at all.
  bool writes_rows() const { return agents_ != nullptr || predator_.has_value(); }
  /// Takes a snapshot of the backend's current instant (navigation step `step`, time t; once the
  /// last one is written) and hands it to the output thread for the trajectory and predator files.
  /// Throws the OutputError of an earlier row that failed.
  void write_rows(std::int64_t step, double t);
  /// Hands one row of metrics.csv to the output thread (after the rows handed in before it).
  void write_metrics(const StepMetrics& m);

  /// The rows handed in so far (what a failing step is cut back to); does not wait.
  Mark mark();
  /// Waits for the rows handed in, then cuts every output back to an earlier mark().
  void cut_back(const Mark& mark);
  /// Waits for the rows handed in, hands everything to the OS and returns the lengths and
  /// digests, for a checkpoint; from the first call on, a failed run leaves the .partial files for
  /// a resume from that checkpoint.
  std::vector<OutputState> sync_for_checkpoint();
  /// Waits for the rows handed in, completes every file and renames it into place; returns them.
  std::vector<OutputFile> commit();
  /// Seconds the output thread spent formatting and writing (beside the run's own thread).
  double background_seconds() const { return worker_->busy_seconds(); }

 private:
  Lengths lengths() const;
  void wait_idle();

  const Scene& scene_;
  std::filesystem::path dir_;
  std::unique_ptr<TrajectoryWriter> agents_;
  std::optional<CsvWriter> predator_;
  std::optional<CsvWriter> metrics_;
  bool kept_ = false;
  // The backend the rows are snapshots of: a snapshot handed out (rows_taken_) may be completed
  // only by it, on this thread (a device's copy), before the output thread can finish its job.
  Backend& rows_from_;
  bool rows_taken_ = false;
  std::mutex marks_m_;
  std::map<std::uint64_t, Lengths> at_job_;  // where the files stood after job k (0: at the start)
  std::uint64_t oldest_mark_ = 0;
  std::unique_ptr<OutputWorker> worker_;  // last: joined before the writers close
};

}  // namespace shoal::sim
