#include "render/video_encoder.hpp"

#include "render/render_error.hpp"

namespace shoal::render {

std::string ffmpeg_file_url(const std::filesystem::path& out) {
  std::error_code ec;
  const std::filesystem::path abs = std::filesystem::absolute(out, ec);
  return "file:" + (ec ? out : abs).string();
}

std::vector<std::string> ffmpeg_arguments(const std::filesystem::path& out, int width, int height, int fps) {
  return {"-hide_banner", "-loglevel", "error", "-nostats",
          // Input: raw frames on stdin. They arrive top row first (the renderer draws y-flipped),
          // so no vflip filter is needed.
          "-f", "rawvideo", "-pix_fmt", "rgba", "-s", std::to_string(width) + "x" + std::to_string(height),
          "-framerate", std::to_string(fps), "-i", "pipe:0", "-an",
          // BT.709 limited range, converted and tagged alike, so players show the colours we drew.
          "-vf", "scale=out_color_matrix=bt709:out_range=tv,format=yuv420p",
          // ultrafast: on two shared cores the encoder, not drawing, bounds the frame rate; frames are
          // flat colour and small shapes, which crf 18 keeps sharp even at this preset.
          "-c:v", "libx264", "-preset", tool_path(kX264PresetEnv, "ultrafast"), "-crf", "18", "-pix_fmt", "yuv420p",
          "-colorspace", "bt709", "-color_primaries", "bt709", "-color_trc", "bt709", "-color_range", "tv",
          // moov atom first, so the file starts playing before it is fully downloaded.
          // "file:" and an absolute path: a name like pipe:1.mp4 or rtmp://x is a file, never a protocol URL.
          "-movflags", "+faststart", "-f", "mp4", "-y", ffmpeg_file_url(out)};
}

VideoEncoder::VideoEncoder(const std::filesystem::path& path, int width, int height, int fps)
    : width_(width), height_(height) {
  if (width % 2 != 0 || height % 2 != 0)
    throw RenderError("video size " + std::to_string(width) + "x" + std::to_string(height) +
                      " must be even in both directions for yuv420p");
  if (fps < 1) throw RenderError("video fps must be at least 1");
  file_ = std::make_unique<PartialFile>(path);  // fails early on an unwritable path
  argv_ = ffmpeg_arguments(file_->temp(), width, height, fps);
  argv_.insert(argv_.begin(), tool_path(kFfmpegEnv, "ffmpeg"));
  ffmpeg_ = std::make_unique<ChildProcess>(argv_, true, "ffmpeg");
}

VideoEncoder::~VideoEncoder() {
  if (ffmpeg_) ffmpeg_->kill();
  ffmpeg_.reset();
  file_.reset();  // removes the partial file unless committed
}

void VideoEncoder::write_frame(std::span<const std::uint8_t> rgba) {
  if (!ffmpeg_) throw RenderError("video encoder already finished");
  if (rgba.size() != static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_) * 4)
    throw RenderError("video frame has " + std::to_string(rgba.size()) + " bytes, expected " +
                      std::to_string(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_) * 4));
  ffmpeg_->write_stdin(rgba.data(), rgba.size());
  ++frames_;
}

void VideoEncoder::finish() {
  if (!ffmpeg_) throw RenderError("video encoder already finished");
  if (frames_ == 0) throw RenderError("no frames were recorded for " + file_->final_path().string());
  ffmpeg_->close_stdin();
  const int code = ffmpeg_->wait();
  const std::string line = ffmpeg_->last_error_line();
  ffmpeg_.reset();
  if (code != 0)
    throw RenderError("ffmpeg failed (exit status " + std::to_string(code) + ")" + (line.empty() ? "" : ": " + line));
  file_->commit();
}

}  // namespace shoal::render
