#include "render/video_encoder.hpp"

#include <chrono>
#include <cstdint>
#include <fstream>
#include <thread>

#include "render/render_error.hpp"
#include "run/signals.hpp"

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

namespace {

// Whether this run is being stopped by a signal (waiting briefly: the same stop may reach ffmpeg
// a moment before shoal's handler runs).
bool run_is_stopping() {
  for (int i = 0; i < 50 && sim::stop_signal() == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  return sim::stop_signal() != 0;
}

}  // namespace

bool mp4_is_complete(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return false;
  std::error_code ec;
  const std::uint64_t size = std::filesystem::file_size(file, ec);
  if (ec || size < 16) return false;
  bool ftyp = false, moov = false, mdat = false;
  std::uint64_t at = 0;
  while (at < size) {
    unsigned char h[16];
    in.seekg(static_cast<std::streamoff>(at));
    if (!in.read(reinterpret_cast<char*>(h), 8)) return false;
    std::uint64_t box = (std::uint64_t{h[0]} << 24) | (std::uint64_t{h[1]} << 16) | (std::uint64_t{h[2]} << 8) | h[3];
    const std::string type(reinterpret_cast<const char*>(h + 4), 4);
    if (box == 1) {  // 64-bit size follows
      if (!in.read(reinterpret_cast<char*>(h + 8), 8)) return false;
      box = 0;
      for (int i = 8; i < 16; ++i) box = (box << 8) | h[i];
    } else if (box == 0) {
      box = size - at;  // to the end of the file
    }
    if (box < 8 || box > size - at) return false;  // cut short: not finalised
    ftyp = ftyp || type == "ftyp";
    moov = moov || type == "moov";
    mdat = mdat || type == "mdat";
    at += box;
  }
  if (!(ftyp && moov && mdat)) return false;
  try {
    run_checked({tool_path("SHOAL_FFPROBE", "ffprobe"), "-v", "error", "-i", ffmpeg_file_url(file)}, "ffprobe");
  } catch (const RenderError& e) {
    // No ffprobe installed: the box structure above is the check.
    if (std::string(e.what()).find("not found") == std::string::npos) return false;
  }
  return true;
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
  if (stopped_) return;
  try {
    ffmpeg_->write_stdin(rgba.data(), rgba.size());
  } catch (const RenderError&) {
    // A stop that reached ffmpeg and shoal together is not a write error.
    if (!run_is_stopping()) throw;
    stopped_ = true;
    return;
  }
  ++frames_;
}

std::string VideoEncoder::finish() {
  if (!ffmpeg_) throw RenderError("video encoder already finished");
  if (frames_ == 0 && !stopped_ && sim::stop_signal() == 0)
    throw RenderError("no frames were recorded for " + file_->final_path().string());
  ffmpeg_->close_stdin();
  const int code = ffmpeg_->wait();
  const std::string line = ffmpeg_->last_error_line();
  ffmpeg_.reset();
  if ((code != 0 || frames_ == 0) && (stopped_ || run_is_stopping())) {
    // ffmpeg got the stop signal too (exit 255 after a signal, or killed by it): what it
    // finalised is kept when it is a whole MP4, and removed otherwise, with a note either way.
    const std::string name = file_->final_path().string();
    if (mp4_is_complete(file_->temp())) {
      file_->commit();
      return name + ": ffmpeg was stopped by the same signal (exit status " + std::to_string(code) +
             ") and finalised the video; kept, it ends where ffmpeg stopped";
    }
    file_.reset();  // removes the temporary
    return name + ": ffmpeg was stopped by the same signal (exit status " + std::to_string(code) +
           ") before the video was whole; removed";
  }
  if (code != 0)
    throw RenderError("ffmpeg failed (exit status " + std::to_string(code) + ")" + (line.empty() ? "" : ": " + line));
  file_->commit();
  return {};
}

}  // namespace shoal::render
