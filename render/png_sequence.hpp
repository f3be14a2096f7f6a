#pragma once
// PNG frames in a folder: frame_000000.png, frame_000001.png, ... written into `<dir>.partial`
// and renamed to `<dir>` on finish(), so an aborted run leaves no half sequence behind.
#include <cstdint>
#include <filesystem>
#include <span>

namespace shoal::render {

/// Writes width x height RGBA frames (top row first) as numbered PNGs.
class PngSequence {
 public:
  /// Creates `<dir>.partial`; throws RenderError if `dir` exists and is not an empty folder, or
  /// cannot be created.
  PngSequence(std::filesystem::path dir, int width, int height);
  /// Removes `<dir>.partial` and its frames unless finish() succeeded.
  ~PngSequence();
  PngSequence(const PngSequence&) = delete;
  PngSequence& operator=(const PngSequence&) = delete;

  /// Writes the next frame; throws RenderError.
  void write_frame(std::span<const std::uint8_t> rgba);
  /// Renames the folder into place; throws RenderError.
  void finish();
  /// The file name of frame `k`, e.g. "frame_000007.png".
  static std::string frame_name(std::int64_t k);

 private:
  std::filesystem::path dir_, staging_;
  int width_, height_;
  std::int64_t frames_ = 0;
  bool finished_ = false;
};

/// Writes one RGBA image (top row first) as a PNG at `path`; throws RenderError.
void write_png(const std::filesystem::path& path, std::span<const std::uint8_t> rgba, int width, int height);

}  // namespace shoal::render
