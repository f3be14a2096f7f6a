#pragma once
// The overlay's font, read and rasterised without a GL context: a TrueType/OpenType file is read
// (a regular file below a size limit), parsed and rendered by FreeType, which validates what it
// reads (stb_truetype, used before, trusts the file: /dev/null, /etc/passwd or a truncated font
// crashed it), and the printable ASCII glyphs are packed into one coverage atlas.
#include <array>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace shoal::render {

/// One glyph of the atlas (the layout of stb_truetype's baked char): its box in the atlas, px,
/// the offset of that box from the pen position (y down) and the pen's advance.
struct AtlasGlyph {
  std::uint16_t x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  float xoff = 0, yoff = 0, xadvance = 0;
};

/// A screen quad of one glyph: pixel corners and atlas texture coordinates.
struct GlyphQuad {
  float x0, y0, x1, y1, s0, t0, s1, t1;
};

/// Printable ASCII (32..126) rasterised into a side x side 8-bit coverage atlas.
struct FontAtlas {
  static constexpr int kFirstChar = 32, kCharCount = 95;
  int side = 0;
  std::vector<std::uint8_t> pixels;  ///< side * side coverage values, row 0 first
  std::array<AtlasGlyph, kCharCount> glyphs{};

  /// The quad of character `c` with the pen at (*x, *y) (baseline, y down); advances *x. False for
  /// a character outside the atlas (nothing drawn).
  bool quad(char c, float* x, float* y, GlyphQuad* q) const;
};

/// Rasterises `font` (the bytes of a font file; `name` names it in messages) at `pixel_height`
/// px from the highest ascender to the lowest descender into a `side` x `side` atlas. Throws
/// RenderError with one line when the bytes are not a usable scalable font, have no glyphs for
/// ASCII text or do not fit the atlas.
FontAtlas bake_font(std::span<const std::uint8_t> font, float pixel_height, int side, const std::string& name);

/// Reads a font file: a regular file of at most 64 MiB, its path without control characters.
/// Throws RenderError naming the file (and `hint`, what to do about it).
std::vector<std::uint8_t> read_font_file(const std::filesystem::path& path, const std::string& hint);

}  // namespace shoal::render
