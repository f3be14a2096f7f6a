#include "render/png_sequence.hpp"

#include <cstdio>
#include <string>

#include "core/input_file.hpp"
#include "render/render_error.hpp"

#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb/stb_image_write.h>

namespace shoal::render {

void write_png(const std::filesystem::path& path, std::span<const std::uint8_t> rgba, int width, int height) {
  if (rgba.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 4)
    throw RenderError("PNG frame has the wrong size for " + path.string());
  // Frames are mostly flat background: a low zlib level is several times faster and barely larger.
  stbi_write_png_compression_level = 3;
  if (stbi_write_png(path.c_str(), width, height, 4, rgba.data(), width * 4) == 0)
    throw RenderError("cannot write PNG " + path.string());
}

std::string PngSequence::frame_name(std::int64_t k) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "frame_%06lld.png", static_cast<long long>(k));
  return buf;
}

PngSequence::PngSequence(std::filesystem::path dir, int width, int height)
    : dir_(std::move(dir)), width_(width), height_(height) {
  if (const std::string why = sim::path_problem("frames folder", dir_.string()); !why.empty()) throw RenderError(why);
  std::error_code ec;
  if (std::filesystem::exists(dir_, ec) &&
      !(std::filesystem::is_directory(dir_, ec) && std::filesystem::is_empty(dir_, ec)))
    throw RenderError("frames folder " + dir_.string() + " exists and is not empty; not overwriting it");
  staging_ = dir_;
  staging_ += ".partial";
  std::filesystem::remove_all(staging_, ec);  // leftovers of an earlier crash
  if (!std::filesystem::create_directories(staging_, ec) || ec)
    throw RenderError("cannot create frames folder " + staging_.string() + ": " +
                      (ec ? ec.message() : std::string("already exists")));
}

PngSequence::~PngSequence() {
  if (finished_) return;
  std::error_code ec;
  std::filesystem::remove_all(staging_, ec);
}

void PngSequence::write_frame(std::span<const std::uint8_t> rgba) {
  const std::filesystem::path final_path = staging_ / frame_name(frames_);
  write_png(final_path, rgba, width_, height_);
  ++frames_;
}

void PngSequence::finish() {
  if (frames_ == 0) throw RenderError("no frames were recorded for " + dir_.string());
  std::error_code ec;
  if (std::filesystem::exists(dir_, ec)) std::filesystem::remove(dir_, ec);  // checked empty at open
  std::filesystem::rename(staging_, dir_, ec);
  if (ec) throw RenderError("cannot rename " + staging_.string() + " to " + dir_.string() + ": " + ec.message());
  finished_ = true;
}

}  // namespace shoal::render
