#include "run/session.hpp"

#include <omp.h>

#include <csignal>
#include <cstdio>
#include <new>
#include <optional>
#include <utility>

#include "core/alloc_error.hpp"
#include "core/folder_lock.hpp"
#include "core/input_file.hpp"
#include "core/output.hpp"
#include "io/checkpoint.hpp"
#include "run/run_folder.hpp"
#include "run/signals.hpp"
#include "run/summary.hpp"
#include "shoal/version.hpp"
#include "sim/memory_estimate.hpp"

namespace shoal::sim {

namespace fs = std::filesystem;

namespace {

// Before a resume: the previous record's plots are out of date whatever happens next (they are
// drawn again at the end when plots are on), and its video segments are carried into the new
// record when they still exist.
std::vector<OutputFile> previous_files_for_resume(const fs::path& dir) {
  std::vector<OutputFile> keep;
  for (const OutputFile& f : recorded_files(dir)) {
    std::error_code ec;
    if (f.role == "plot")
      fs::remove(f.path, ec);
    else if ((f.role == "video" || f.role == "frame") && fs::exists(f.path, ec))
      keep.push_back(f);
  }
  return keep;
}

// One `shoal run` or `shoal resume`. Its members are held in the order they are made, so that
// on the way out (an error thrown) the observers (ffmpeg) are gone before the folder's lock is.
class Session {
 public:
  Session(const SessionOptions& o, const SessionHooks& hooks) : o_(o), hooks_(hooks) {}

  int run() {
    check_paths();
    load();
    if (hooks_.before_folder)
      if (const int code = hooks_.before_folder(*scene_); code >= 0) return code;
    if (o_.threads > 0) omp_set_num_threads(o_.threads);
    opt_.out_dir = checkpoint_          ? fs::path(o_.resume_dir)
                   : o_.out_dir.empty() ? fs::path("runs") / scene_->params.scene.name
                                        : fs::path(o_.out_dir);
    opt_.checkpoint_every = o_.checkpoint_every;
    opt_.threads = o_.threads > 0 ? o_.threads : omp_get_max_threads();
    opt_.command_line = o_.command_line;
    const bool plots = scene_->params.output.plots && !o_.no_plots;
    if (!hooks_.observers && (!o_.video_path.empty() || !o_.frames_dir.empty() || plots)) {
      std::fprintf(stderr, "shoal: error: --video/--frames/plots: this build has no renderer (use --no-plots)\n");
      return 1;
    }
    if (!o_.video_path.empty() && fs::exists(o_.video_path) && !o_.force)
      throw OutputError(o_.video_path + ": file exists (use --force to replace it)");
    prepare_folder();
    if (hooks_.observers) observers_ = hooks_.observers(*scene_, {opt_.out_dir, o_.video_path, o_.frames_dir, plots});
    std::vector<RunObserver*> observers;
    for (const std::unique_ptr<RunObserver>& x : observers_) observers.push_back(x.get());
    install_stop_handlers();
    set_stop_record_dir(opt_.out_dir);
    const RunResult r = run_scene(*scene_, opt_, observers, terminal_progress(o_.quiet));
    return finish(r);
  }

 private:
  // A path with a control character is refused before anything is read or created
  // (docs/robustness.md, "Hostile input").
  void check_paths() const {
    for (const auto& [what, path] : {std::pair<const char*, const std::string*>{"scene", &o_.scene_path},
                                     {"--out", &o_.out_dir},
                                     {"--video", &o_.video_path},
                                     {"--frames", &o_.frames_dir},
                                     {"resume folder", &o_.resume_dir}})
      if (!path->empty())
        if (const std::string why = path_problem(what, *path); !why.empty()) throw SceneError(why);
  }

  // The scene: a new run's file with its overrides, or a resume's from its checkpoint.
  void load() {
    if (!o_.resume_dir.empty()) {
      const fs::path ck = fs::path(o_.resume_dir) / kCheckpointName;
      checkpoint_ = read_checkpoint(ck);
      if (checkpoint_->git_revision != kGitRevision)
        std::fprintf(stderr,
                     "shoal: warning: the checkpoint was written by build %s, this is %s; the continuation is "
                     "bitwise the same only with the same build\n",
                     checkpoint_->git_revision.c_str(), kGitRevision);
      scene_.emplace(checkpoint_->scene(ck, o_.backend));
    } else {
      std::vector<std::string> sets = o_.sets;
      if (!o_.backend.empty()) sets.push_back("scene.backend=" + o_.backend);
      scene_.emplace(load_scene(o_.scene_path, sets));
    }
    check_sizes(*scene_);
  }

  // One process writes a folder: the lock is taken before the folder is checked or changed and
  // held until the session ends; a second run or resume gets one line, exit 1. A resume then
  // checks that the checkpoint belongs to the folder's outputs (run id, lengths, SHA-256) before
  // anything in it is touched (a refusal is exit 2, the folder as found) and carries its video
  // segments; a new run's folder is emptied of an earlier run's results (--force) or refused.
  void prepare_folder() {
    {
      std::error_code ec;
      if (!checkpoint_ && !fs::exists(opt_.out_dir, ec)) fs::create_directories(opt_.out_dir, ec);
      if (fs::is_directory(opt_.out_dir, ec)) lock_.emplace(opt_.out_dir);
    }
    if (checkpoint_) {
      verified_ = check_resume_folder(*scene_, opt_.out_dir, *checkpoint_);
      opt_.resume = &*verified_;
      opt_.earlier_files = previous_files_for_resume(opt_.out_dir);
    } else {
      for (const std::string& note : prepare_output_dir(opt_.out_dir, o_.force))
        std::fprintf(stderr, "shoal: note: %s\n", note.c_str());
    }
  }

  // The command's lines and exit code.
  int finish(const RunResult& r) const {
    if (r.status == RunStatus::kFailed) {
      std::fprintf(stderr, "shoal: error: %s\n", r.error.c_str());
      return 1;
    }
    if (r.status == RunStatus::kInterrupted) {
      std::fprintf(stderr,
                   "shoal: interrupted by %s after navigation step %lld of %lld; outputs are valid so far and "
                   "%s holds a checkpoint (continue with: shoal resume %s)\n",
                   r.signal == SIGTERM ? "SIGTERM" : "SIGINT", static_cast<long long>(r.steps),
                   static_cast<long long>(r.total_steps), (opt_.out_dir / kCheckpointName).c_str(),
                   opt_.out_dir.c_str());
    } else {
      for (const std::string& line : summary_lines(*scene_, r)) std::printf("%s\n", line.c_str());
    }
    for (const std::unique_ptr<RunObserver>& x : observers_)
      for (const std::string& line : x->report()) std::printf("%s\n", line.c_str());
    for (const OutputFile& f : r.files)
      if (f.role == "plot") std::printf("plot: %s\n", f.path.c_str());
    if (r.status == RunStatus::kInterrupted) return 128 + r.signal;  // 130 SIGINT, 143 SIGTERM
    std::printf("outputs: %s\n", opt_.out_dir.string().c_str());
    return 0;
  }

  const SessionOptions& o_;
  const SessionHooks& hooks_;
  std::optional<Checkpoint> checkpoint_;
  std::optional<Scene> scene_;
  RunOptions opt_;
  std::optional<FolderLock> lock_;
  std::optional<VerifiedResume> verified_;
  std::vector<std::unique_ptr<RunObserver>> observers_;
};

}  // namespace

int report_error(const std::exception& e) {
  if (dynamic_cast<const CheckpointError*>(&e) != nullptr || dynamic_cast<const SceneError*>(&e) != nullptr) {
    std::fprintf(stderr, "shoal: error: %s\n", e.what());
    return 2;
  }
  if (dynamic_cast<const std::bad_alloc*>(&e) != nullptr) {
    // Say how much could not be allocated (AllocationError) rather than "std::bad_alloc".
    std::fprintf(stderr,
                 "shoal: error: out of memory: %s (raise the memory limit, ulimit -v, or make the fleet "
                 "smaller)\n",
                 dynamic_cast<const AllocationError*>(&e) ? e.what() : "an allocation failed");
    return 1;
  }
  std::fprintf(stderr, "shoal: error: %s\n", e.what());
  return 1;
}

int run_session(const SessionOptions& options, const SessionHooks& hooks) {
  try {
    Session session(options, hooks);
    return session.run();
  } catch (const std::exception& e) {
    return report_error(e);
  }
}

}  // namespace shoal::sim
