#pragma once
// H.264 MP4 through an ffmpeg child process fed raw RGBA frames on a pipe.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "render/child_process.hpp"
#include "render/output_file.hpp"

namespace shoal::render {

/// Environment variable naming the ffmpeg binary (default "ffmpeg" on PATH).
inline constexpr const char* kFfmpegEnv = "SHOAL_FFMPEG";

/// Environment variable overriding the x264 preset (default "ultrafast"; "veryfast" = smaller files).
inline constexpr const char* kX264PresetEnv = "SHOAL_X264_PRESET";

/// Encodes width x height RGBA frames (top row first) at `fps` to an H.264 yuv420p MP4
/// (BT.709, faststart) at `path`, written as `path.partial` until finish().
class VideoEncoder {
 public:
  /// Starts ffmpeg; throws RenderError for an odd size, an unwritable path or a missing ffmpeg.
  VideoEncoder(const std::filesystem::path& path, int width, int height, int fps);
  /// Kills ffmpeg and deletes the partial file unless finish() succeeded.
  ~VideoEncoder();
  VideoEncoder(const VideoEncoder&) = delete;
  VideoEncoder& operator=(const VideoEncoder&) = delete;

  /// Sends one frame (width*height*4 bytes); throws RenderError if ffmpeg has died, unless it
  /// stopped with a stop signal that reached shoal too (a systemd or cgroup stop): then the frames
  /// from here on are dropped and finish() decides what is left.
  void write_frame(std::span<const std::uint8_t> rgba);
  /// Ends input, waits for ffmpeg, checks its exit status and renames the file into place; throws
  /// RenderError when ffmpeg failed. When ffmpeg was stopped by the signal that stops the run
  /// (not a write error), the MP4 it finalised is kept if it is valid and removed if not, and
  /// the returned note (one line) says which; otherwise the note is empty.
  std::string finish();
  /// The ffmpeg command line (for run.json or messages).
  const std::vector<std::string>& command() const { return argv_; }
  /// Frames sent so far.
  std::int64_t frames() const { return frames_; }

 private:
  int width_, height_;
  std::vector<std::string> argv_;
  std::unique_ptr<PartialFile> file_;
  std::unique_ptr<ChildProcess> ffmpeg_;
  std::int64_t frames_ = 0;
  bool stopped_ = false;  // ffmpeg ended with the run's stop signal; frames are dropped
};

/// True when `file` is a whole MP4: top-level boxes that tile the file exactly, with ftyp, moov
/// and mdat, and (when ffprobe is installed) readable by ffprobe.
bool mp4_is_complete(const std::filesystem::path& file);

/// The output as ffmpeg must see it: "file:" and the absolute path (so "pipe:1.mp4" is a file).
std::string ffmpeg_file_url(const std::filesystem::path& out);

/// ffmpeg's arguments for encoding to `out` (no binary name first).
std::vector<std::string> ffmpeg_arguments(const std::filesystem::path& out, int width, int height, int fps);

}  // namespace shoal::render
