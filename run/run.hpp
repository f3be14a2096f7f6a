#pragma once
// A whole run: the simulation loop with its outputs (agents.csv, metrics.csv, predator.csv,
// run.json) and the observers (video) that watch it.
#include <csignal>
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

struct Checkpoint;

/// Installs the SIGINT/SIGTERM handlers: the first signal asks the run loop to stop at the next
/// navigation-step boundary, a second one is absorbed, a third one (or a stop that takes longer
/// than SHOAL_STOP_TIMEOUT seconds, default 300) aborts and records "aborted" in run.json;
/// SIGXFSZ is ignored so that a file-size limit is a write error naming the file.
void install_stop_handlers();
/// The signal that asked the run to stop, or 0.
int stop_signal();

/// The output folder an aborted stop records itself in (run.json, "status": "aborted"); set
/// before the run starts.
void set_stop_record_dir(const std::filesystem::path& dir);
/// Asks the run to stop as if `signal` had arrived (tests; 0 clears the request).
void request_stop(int signal);

/// How to run a scene.
struct RunOptions {
  std::filesystem::path out_dir;          ///< folder for the outputs (prepare_output_dir already ran for a new run)
  int threads = 0;                        ///< OpenMP threads recorded in run.json (the caller sets them)
  std::string command_line;               ///< recorded in run.json
  std::int64_t checkpoint_every = 0;      ///< navigation steps between checkpoints (0: only when stopped)
  const Checkpoint* resume = nullptr;     ///< continue this checkpoint's run in out_dir (shoal resume)
  std::vector<OutputFile> earlier_files;  ///< files of this run written before (a resumed run's first video segment):
                                          ///< listed in run.json again
  const ResumeCheck* verified =
      nullptr;  ///< check_resume_folder's result, when the caller ran it before touching the folder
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

/// Lines summarising a run for the terminal.
std::vector<std::string> summary_lines(const Scene& scene, const RunResult& r);

}  // namespace shoal::sim
