#pragma once
// A whole run: the simulation loop with its outputs (agents.csv, metrics.csv, predator.csv,
// run.json) and the observers (video) that watch it. The stop signals are run/signals.hpp, the
// terminal's lines run/summary.hpp, the command around a run (lock, checks, folder) run/session.hpp.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "run/run_outputs.hpp"
#include "scene/scene.hpp"
#include "sim/frame.hpp"
#include "sim/metrics.hpp"

namespace shoal::sim {

/// How to run a scene.
struct RunOptions {
  std::filesystem::path out_dir;           ///< folder for the outputs (prepare_output_dir already ran for a new run)
  int threads = 0;                         ///< OpenMP threads recorded in run.json (the caller sets them)
  std::string command_line;                ///< recorded in run.json
  std::int64_t checkpoint_every = 0;       ///< navigation steps between checkpoints (0: only when stopped)
  const VerifiedResume* resume = nullptr;  ///< continue this checkpoint's run in out_dir (shoal resume), its
                                           ///< folder checked by check_resume_folder before anything was touched
  std::vector<OutputFile> earlier_files;   ///< files of this run written before (a resumed run's first video segment):
                                           ///< listed in run.json again
};

/// How a run ended.
enum class RunStatus {
  kComplete,     ///< every step done, outputs complete
  kInterrupted,  ///< stopped by a signal at a step boundary: outputs valid so far, checkpoint written
  kFailed,       ///< a step failed (non-finite value, singular controller): outputs kept to the step before
};

/// Something that watches the run (the video recorder) or acts when it ends (the plots).
class RunObserver {
 public:
  virtual ~RunObserver() = default;
  /// True to receive frames: at t = 0 (or the resumed instant) and video.frames_per_step per step.
  virtual bool wants_frames() const = 0;
  /// True when this observer draws frames whose poses stay on the device (FrameView::device),
  /// so the backend need not read them back for it; false by default.
  virtual bool draws_from_device() const { return false; }
  /// One frame.
  virtual void on_frame(const FrameView&) {}
  /// The run ended with `status`, its row outputs committed: complete this observer's own files
  /// and return them (run.json lists them).
  virtual std::vector<OutputFile> finish(RunStatus status) = 0;
  /// Lines for the terminal (stdout) once the run has ended and its summary is printed (the
  /// video's name and frames); none by default.
  virtual std::vector<std::string> report() const { return {}; }
};

/// Called after each navigation step with (steps done, steps in all, wall seconds so far).
using ProgressFn = std::function<void(std::int64_t, std::int64_t, double)>;

/// Wall seconds by part of the run (run.json "timing").
struct RunTiming {
  double simulation = 0;  ///< the backend: navigation and control substeps
  double metrics = 0;     ///< metrics of each step
  double writing = 0;     ///< rows, metrics.csv, checkpoints, commits and run.json, on the run's thread
  /// the output thread formatting and writing rows and metrics.csv, beside the run's thread
  double writing_in_background = 0;
  double rendering = 0;  ///< frames handed to observers (drawing, readback, encoding as it goes)
  double finishing = 0;  ///< observers completing their files (the video's tail, plots)
};

/// What a run ended with.
struct RunResult {
  RunStatus status = RunStatus::kComplete;
  int signal = 0;                ///< the signal that stopped it (kInterrupted)
  std::string error;             ///< one line (kFailed)
  std::string run_id;            ///< 32 hex digits, made when the run started (kept by resumes)
  std::int64_t steps = 0;        ///< navigation steps completed
  std::int64_t total_steps = 0;  ///< navigation steps of the whole run
  double wall_seconds = 0;
  RunTiming timing;                 ///< this process's share of wall_seconds, by part
  StepMetrics last;                 ///< metrics of the last step
  double min_pair_dist = 0;         ///< minimum over the run, m (NaN if no pair came within R)
  std::int64_t max_components = 0;  ///< maximum over the run
  double reach_time = -1;           ///< first t with >= 90% of agents within reach, s (-1: never)
  double min_predator_dist = 0;     ///< minimum over the run, m
  std::vector<std::string> notes;   ///< extra summary lines (single-agent error samples)
  std::vector<OutputFile> files;    ///< every file the run wrote (run.json's list)
};

/// Runs the scene to its end (or to a stop request, or a failing step; see RunStatus), writing
/// every output atomically into options.out_dir, checkpointing every options.checkpoint_every
/// steps and when stopped, and finally run.json. Throws SceneError, OutputError or
/// CheckpointError with one line; nothing half-written is left looking complete.
RunResult run_scene(const Scene& scene, const RunOptions& options, const std::vector<RunObserver*>& observers,
                    const ProgressFn& progress = {});

}  // namespace shoal::sim
