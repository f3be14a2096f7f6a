#pragma once
// What the CLI drives: a renderer, a readback ring, and the outputs (MP4 and/or PNG frames).
#include <cstdint>
#include <filesystem>
#include <memory>
#include <vector>

#include "render/png_sequence.hpp"
#include "render/readback.hpp"
#include "render/renderer.hpp"
#include "render/video_encoder.hpp"
#include "scene/scene.hpp"
#include "sim/frame.hpp"

namespace shoal::render {

/// Records frames of a run. With both paths empty it still draws and reads back (benchmarks).
class VideoRecorder {
 public:
  /// Opens the outputs and the context: `mp4` (empty = none) and `frames_dir` (empty = none).
  /// Throws RenderError (unusable EGL, missing ffmpeg, unwritable path, bad video keys).
  VideoRecorder(const sim::SceneParams& p, std::filesystem::path mp4, std::filesystem::path frames_dir);
  /// Aborts if finish() did not succeed: kills ffmpeg, deletes temporary files.
  ~VideoRecorder();
  VideoRecorder(const VideoRecorder&) = delete;
  VideoRecorder& operator=(const VideoRecorder&) = delete;

  /// Draws `f` and queues its readback; hands older frames to the outputs. Throws RenderError.
  void add_frame(const sim::FrameView& f);
  /// Draws what is still in the readback ring, completes the MP4 and PNGs; returns the encoder's
  /// note (one line, empty normally: see VideoEncoder::finish).
  std::string finish();
  /// Frames added so far.
  std::int64_t frames() const { return frames_; }
  /// Its renderer draws frames whose agents stay on the device (FrameView::device), reading them
  /// back (FrameView::host) only for a frame that needs them here (density, trails, links, ...).
  bool draws_from_device() const { return true; }
  /// The renderer (tests, and the context's description for run.json).
  Renderer& renderer() { return renderer_; }

 private:
  void deliver(std::span<const std::uint8_t> rgba);
  Renderer renderer_;
  Readback readback_;
  std::unique_ptr<VideoEncoder> encoder_;
  std::unique_ptr<PngSequence> png_;
  std::int64_t frames_ = 0;
  bool finished_ = false;
};

}  // namespace shoal::render
