#pragma once
// A whole run: the simulation loop with its outputs (agents.csv, metrics.csv, predator.csv,
// run.json) and the observers (video) that watch it.
#include <csignal>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "sim/frame.hpp"
#include "sim/metrics.hpp"
#include "sim/scene.hpp"

namespace shoal::sim {

struct Checkpoint;

/// Installs the SIGINT/SIGTERM handlers: the first signal asks the run loop to stop at the next
/// navigation-step boundary (a second one kills at once); SIGXFSZ is ignored so that a file-size
/// limit is a write error naming the file.
void install_stop_handlers();
/// The signal that asked the run to stop, or 0.
int stop_signal();
/// Asks the run to stop as if `signal` had arrived (tests; 0 clears the request).
void request_stop(int signal);

/// How to run a scene.
struct RunOptions {
  std::filesystem::path out_dir;  ///< folder for the outputs
  bool force = false;             ///< allow a non-empty out_dir (its files are replaced)
  bool dir_prepared = false;      ///< the caller already ran prepare_output_dir (e.g. to put a video there)
  int threads = 0;                ///< OpenMP threads recorded in run.json (the caller sets them)
  std::string command_line;       ///< recorded in run.json
  std::int64_t checkpoint_every = 0;  ///< navigation steps between checkpoints (0: only when stopped)
  const Checkpoint* resume = nullptr; ///< continue this checkpoint's run in out_dir (shoal resume)
};

/// Something that watches the run frame by frame (the video recorder).
class RunObserver {
 public:
  virtual ~RunObserver() = default;
  /// One frame: at t = 0 and video.frames_per_step times per navigation step.
  virtual void on_frame(const FrameView& f) = 0;
  /// The run ended normally; complete the output.
  virtual void finish() = 0;
};

/// Called after each navigation step with (steps done, steps in all, wall seconds so far).
using ProgressFn = std::function<void(std::int64_t, std::int64_t, double)>;

/// How a run ended.
enum class RunStatus {
  kComplete,     ///< every step done, outputs complete
  kInterrupted,  ///< stopped by a signal at a step boundary: outputs valid so far, checkpoint written
  kFailed,       ///< a step failed (non-finite value, singular controller): outputs kept to the step before
};

/// What a run ended with.
struct RunResult {
  RunStatus status = RunStatus::kComplete;
  int signal = 0;                   ///< the signal that stopped it (kInterrupted)
  std::string error;                ///< one line (kFailed)
  std::int64_t steps = 0;           ///< navigation steps completed
  std::int64_t total_steps = 0;     ///< navigation steps of the whole run
  double wall_seconds = 0;
  StepMetrics last;                 ///< metrics of the last step
  double min_pair_dist = 0;         ///< minimum over the run, m (NaN if no pair came within R)
  std::int64_t max_components = 0;  ///< maximum over the run
  double reach_time = -1;           ///< first t with >= 90% of agents within reach, s (-1: never)
  double min_predator_dist = 0;     ///< minimum over the run, m
  std::vector<std::string> notes;   ///< extra summary lines (single-agent error samples)
};

/// Runs the scene to its end (or to a stop request, or a failing step; see RunStatus), writing
/// every output atomically into options.out_dir, and checkpoints every options.checkpoint_every
/// steps and when stopped. Throws SceneError, OutputError or CheckpointError with one line;
/// nothing half-written is left looking complete.
RunResult run_scene(const Scene& scene, const RunOptions& options, const std::vector<RunObserver*>& observers,
                    const ProgressFn& progress = {});

/// Lines summarising a run for the terminal.
std::vector<std::string> summary_lines(const Scene& scene, const RunResult& r);

}  // namespace shoal::sim
