#pragma once
// `shoal run` and `shoal resume` around the run loop, in this order: the paths are checked, the
// scene loads (a resume's from its checkpoint) and its sizes are checked, the backend's own checks
// run (a hook: the GPU preflight, the MPI ranks), the folder is locked, a resume's folder is
// checked against its checkpoint or a new run's folder is prepared (--force), the observers are
// made (a factory: the video and plots live in render/, above this layer), the stop handlers go
// in, the scene runs, and the command's lines and exit code follow. app/main.cpp parses the
// command line and calls run_session; tests call it in-process (tests/test_run_session.cpp).
#include <cstdint>
#include <exception>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "run/run.hpp"
#include "scene/scene.hpp"

namespace shoal::sim {

/// What the command line asked of `shoal run` or `shoal resume`.
struct SessionOptions {
  std::string scene_path;             ///< run: the scene file
  std::vector<std::string> sets;      ///< run: KEY=VALUE overrides in order (--set, then --seed)
  std::string resume_dir;             ///< resume: the interrupted run's folder (empty: a new run)
  std::string out_dir;                ///< run: the output folder (empty: runs/<scene name>)
  std::string video_path;             ///< --video: an MP4 of the run (empty: none)
  std::string frames_dir;             ///< --frames: the video's frames as PNG files (empty: none)
  std::string backend;                ///< --backend cpu|gpu (empty: the scene's, or the checkpoint's)
  int threads = 0;                    ///< --threads (0: all cores)
  std::int64_t checkpoint_every = 0;  ///< --checkpoint-every K navigation steps (0: only when stopped)
  bool force = false;                 ///< --force: replace the results in the folder (run), the video (resume)
  bool no_plots = false;              ///< --no-plots
  bool quiet = false;                 ///< --quiet: no progress
  std::string command_line;           ///< recorded in run.json
};

/// What the observers of a run are asked to write (SessionHooks::observers).
struct ObserverRequest {
  std::filesystem::path out_dir;  ///< the run's folder, locked, checked and prepared
  std::string video_path;         ///< --video (empty: none)
  std::string frames_dir;         ///< --frames (empty: none)
  bool plots = false;             ///< output.plots, unless --no-plots
};

/// What the layers above run/ add to a session; each may be left empty.
struct SessionHooks {
  /// After the scene loads and its sizes are checked, before the folder is touched: the backend's
  /// own checks (the GPU preflight, which prints its notes; the MPI ranks). Returns an exit code
  /// to end the session with (an MPI rank other than 0 once its part is done, a refusal), or -1
  /// to go on. May throw, as the session does (SceneError: exit 2).
  std::function<int(const Scene&)> before_folder;
  /// Makes the run's observers (the video, the plots), once the folder is ready, in the order
  /// they are served. Without it a video, frames or plots are refused: the build has no renderer.
  std::function<std::vector<std::unique_ptr<RunObserver>>(const Scene&, const ObserverRequest&)> observers;
};

/// Runs `shoal run` (options.resume_dir empty) or `shoal resume`, printing what the command
/// prints: progress and errors on stderr, the summary and the files on stdout. Returns the exit
/// code: 0 complete; 1 a failed step, an output error or a refused folder (another shoal writes
/// it); 2 a refused scene or checkpoint; 128 + the signal when a signal stopped it.
int run_session(const SessionOptions& options, const SessionHooks& hooks = {});

/// Prints `e` as the command's one error line ("shoal: error: ...") and returns its exit code:
/// 2 for a scene or checkpoint refusal, 1 otherwise; an allocation failure says how much could
/// not be allocated.
int report_error(const std::exception& e);

}  // namespace shoal::sim
