#include "render/run_observers.hpp"

#include <cstdio>
#include <string>

#include "render/plots.hpp"
#include "render/video_recorder.hpp"

namespace shoal::render {

namespace fs = std::filesystem;

namespace {

// The video recorder as a run observer.
class VideoObserver final : public sim::RunObserver {
 public:
  VideoObserver(const sim::SceneParams& p, const fs::path& mp4, const fs::path& frames)
      : rec_(p, mp4, frames), mp4_(mp4), frames_dir_(frames) {}
  bool wants_frames() const override { return true; }
  bool draws_from_device() const override { return rec_.draws_from_device(); }
  void on_frame(const sim::FrameView& f) override { rec_.add_frame(f); }
  std::vector<sim::OutputFile> finish(sim::RunStatus) override {
    // ffmpeg stopped by the same signal is a note, not an error (docs/robustness.md, "Nothing lost").
    if (const std::string note = rec_.finish(); !note.empty()) std::fprintf(stderr, "shoal: note: %s\n", note.c_str());
    std::vector<sim::OutputFile> files;
    if (!mp4_.empty()) files.push_back({mp4_, "video"});
    std::error_code ec;
    if (!frames_dir_.empty())
      for (const fs::directory_entry& e : fs::directory_iterator(frames_dir_, ec))
        if (e.path().extension() == ".png") files.push_back({e.path(), "frame"});
    return files;
  }
  std::vector<std::string> report() const override {
    std::vector<std::string> lines;
    if (!mp4_.empty()) lines.push_back("video: " + mp4_.string() + " (" + std::to_string(rec_.frames()) + " frames)");
    if (!frames_dir_.empty()) lines.push_back("frames: " + frames_dir_.string());
    return lines;
  }

 private:
  VideoRecorder rec_;
  fs::path mp4_, frames_dir_;
};

// The plots, drawn from the committed CSVs when the run ends (complete or interrupted).
class PlotObserver final : public sim::RunObserver {
 public:
  PlotObserver(const fs::path& dir, const sim::SceneParams& p) : dir_(dir), p_(p) {}
  bool wants_frames() const override { return false; }
  std::vector<sim::OutputFile> finish(sim::RunStatus status) override {
    std::vector<sim::OutputFile> files;
    if (status == sim::RunStatus::kFailed) return files;
    for (const fs::path& f : write_plots(dir_, p_)) files.push_back({f, "plot"});
    return files;
  }

 private:
  fs::path dir_;
  const sim::SceneParams& p_;
};

}  // namespace

std::vector<std::unique_ptr<sim::RunObserver>> run_observers(const sim::Scene& scene,
                                                             const sim::ObserverRequest& request) {
  std::vector<std::unique_ptr<sim::RunObserver>> observers;
  if (!request.video_path.empty() || !request.frames_dir.empty())
    observers.push_back(std::make_unique<VideoObserver>(scene.params, request.video_path, request.frames_dir));
  if (request.plots) observers.push_back(std::make_unique<PlotObserver>(request.out_dir, scene.params));
  return observers;
}

}  // namespace shoal::render
