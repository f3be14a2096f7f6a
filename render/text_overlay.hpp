#pragma once
// Text drawn into the frame: a TrueType font (FreeType, render/font_atlas.hpp) baked once into an
// R8 texture atlas, then one textured quad per glyph over a translucent box.
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "render/font_atlas.hpp"

namespace shoal::render {

/// Environment variable overriding the overlay's TrueType font file.
inline constexpr const char* kFontEnv = "SHOAL_FONT";
/// The default font (Debian fonts-dejavu-core).
inline constexpr const char* kDefaultFont = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

/// A pixel rectangle, origin top-left, y down.
struct PixelRect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

/// Draws lines of ASCII text in the top-left corner of the current framebuffer. Needs a current
/// GLES 3 context for its whole life.
class TextOverlay {
 public:
  /// Loads and bakes the font at `pixel_height` px; throws RenderError (one line naming the file)
  /// if it is not a regular file, too large, or not a usable font.
  TextOverlay(const std::filesystem::path& font, float pixel_height);
  ~TextOverlay();
  TextOverlay(const TextOverlay&) = delete;
  TextOverlay& operator=(const TextOverlay&) = delete;

  /// Draws `lines` at the top-left of a width x height viewport; returns the box it covered.
  PixelRect draw(const std::vector<std::string>& lines, int width, int height);
  /// The box `lines` would cover, without drawing.
  PixelRect measure(const std::vector<std::string>& lines) const;
  /// Height of one line, px (line i's top is at padding() + i * line_height()).
  int line_height() const;
  /// Space between the box edge and the text, px.
  static constexpr int padding() { return 6; }

 private:
  static constexpr int kAtlas = 512;  // atlas side, px: ASCII 32..126 fits up to ~48 px glyphs
  float pixel_height_;
  std::array<AtlasGlyph, FontAtlas::kCharCount> glyphs_{};
  unsigned texture_ = 0, program_ = 0, vao_ = 0, vbo_ = 0;
  int u_viewport_ = -1, u_color_ = -1, u_mode_ = -1;
};

/// The font path the overlay uses: $SHOAL_FONT, else kDefaultFont.
std::filesystem::path overlay_font_path();

}  // namespace shoal::render
