#include "render/video_recorder.hpp"

#include "render/render_error.hpp"

namespace shoal::render {

VideoRecorder::VideoRecorder(const sim::SceneParams& p, std::filesystem::path mp4, std::filesystem::path frames_dir)
    : renderer_(render_options(p), p.video), readback_(renderer_.width(), renderer_.height()) {
  if (p.video.fps < 1 || p.video.fps > 240)
    throw RenderError("video.fps = " + std::to_string(p.video.fps) + " is outside 1..240");
  if (!mp4.empty())
    encoder_ =
        std::make_unique<VideoEncoder>(mp4, renderer_.width(), renderer_.height(), static_cast<int>(p.video.fps));
  if (!frames_dir.empty()) png_ = std::make_unique<PngSequence>(frames_dir, renderer_.width(), renderer_.height());
}

VideoRecorder::~VideoRecorder() {
  // The readback ring's buffers belong to our context, which may not be current on this thread.
  try {
    renderer_.context().make_current();
  } catch (const RenderError&) {
  }
  // encoder_ and png_ delete their temporary outputs unless they finished.
}

void VideoRecorder::deliver(std::span<const std::uint8_t> rgba) {
  if (encoder_) encoder_->write_frame(rgba);
  if (png_) png_->write_frame(rgba);
}

void VideoRecorder::add_frame(const sim::FrameView& f) {
  if (finished_) throw RenderError("video recorder already finished");
  renderer_.draw(f);
  readback_.push(renderer_.framebuffer(), [this](std::span<const std::uint8_t> rgba) { deliver(rgba); });
  ++frames_;
}

std::string VideoRecorder::finish() {
  if (finished_) return {};
  renderer_.context().make_current();
  readback_.flush([this](std::span<const std::uint8_t> rgba) { deliver(rgba); });
  std::string note;
  if (encoder_) note = encoder_->finish();
  if (png_) png_->finish();
  finished_ = true;
  return note;
}

}  // namespace shoal::render
