#include "render/font_atlas.hpp"

#include <ft2build.h>
#include FT_FREETYPE_H

#include <cmath>
#include <cstring>

#include "core/input_file.hpp"
#include "render/render_error.hpp"

namespace shoal::render {

namespace {

// FreeType's library and face, released however bake_font ends.
struct Ft {
  FT_Library lib = nullptr;
  FT_Face face = nullptr;
  ~Ft() {
    if (face != nullptr) FT_Done_Face(face);
    if (lib != nullptr) FT_Done_FreeType(lib);
  }
};

std::string ft_reason(FT_Error e) {
  const char* s = FT_Error_String(e);  // NULL unless FreeType was built with error strings
  return s != nullptr ? std::string(s) : "FreeType error " + std::to_string(e);
}

}  // namespace

bool FontAtlas::quad(char c, float* x, float* y, GlyphQuad* q) const {
  const int i = static_cast<unsigned char>(c) - kFirstChar;
  if (i < 0 || i >= kCharCount) return false;
  // The arithmetic of stb_truetype's stbtt_GetBakedQuad (OpenGL fill rule): corners on whole pixels.
  const AtlasGlyph& g = glyphs[static_cast<std::size_t>(i)];
  const float inv = 1.0f / static_cast<float>(side);
  const float rx = std::floor(*x + g.xoff + 0.5f), ry = std::floor(*y + g.yoff + 0.5f);
  q->x0 = rx;
  q->y0 = ry;
  q->x1 = rx + static_cast<float>(g.x1 - g.x0);
  q->y1 = ry + static_cast<float>(g.y1 - g.y0);
  q->s0 = static_cast<float>(g.x0) * inv;
  q->t0 = static_cast<float>(g.y0) * inv;
  q->s1 = static_cast<float>(g.x1) * inv;
  q->t1 = static_cast<float>(g.y1) * inv;
  *x += g.xadvance;
  return true;
}

FontAtlas bake_font(std::span<const std::uint8_t> font, float pixel_height, int side, const std::string& name) {
  const std::string bad = "overlay font " + name + " is not a usable font: ";
  if (font.empty()) throw RenderError(bad + "the file is empty");
  if (!(pixel_height >= 4.0f && pixel_height <= 256.0f)) throw RenderError(bad + "pixel height out of range");
  Ft ft;
  if (const FT_Error e = FT_Init_FreeType(&ft.lib)) throw RenderError("cannot start FreeType: " + ft_reason(e));
  if (const FT_Error e = FT_New_Memory_Face(ft.lib, font.data(), static_cast<FT_Long>(font.size()), 0, &ft.face))
    throw RenderError(bad + (e == FT_Err_Unknown_File_Format
                                 ? std::string("not a TrueType or OpenType file (or a truncated one)")
                                 : ft_reason(e)));
  if (!FT_IS_SCALABLE(ft.face)) throw RenderError(bad + "not a scalable (outline) font");
  if (FT_Select_Charmap(ft.face, FT_ENCODING_UNICODE) != 0) throw RenderError(bad + "no Unicode character map");
  // Height from the highest ascender to the lowest descender, as stbtt_ScaleForPixelHeight.
  FT_Size_RequestRec req{};
  req.type = FT_SIZE_REQUEST_TYPE_REAL_DIM;
  req.height = static_cast<FT_Long>(std::lround(pixel_height * 64.0f));
  if (const FT_Error e = FT_Request_Size(ft.face, &req)) throw RenderError(bad + "cannot scale it: " + ft_reason(e));

  FontAtlas a;
  a.side = side;
  a.pixels.assign(static_cast<std::size_t>(side) * static_cast<std::size_t>(side), 0);
  int pen_x = 1, pen_y = 1, row_h = 0, missing = 0;
  for (int i = 0; i < FontAtlas::kCharCount; ++i) {
    const FT_ULong ch = static_cast<FT_ULong>(FontAtlas::kFirstChar + i);
    const FT_UInt index = FT_Get_Char_Index(ft.face, ch);
    if (index == 0 && ch != ' ') ++missing;
    // Unhinted outlines (no bytecode interpreter), as stb drew them; embedded bitmaps ignored.
    if (const FT_Error e = FT_Load_Glyph(ft.face, index, FT_LOAD_NO_HINTING | FT_LOAD_NO_BITMAP))
      throw RenderError(bad + "glyph of '" + std::string(1, static_cast<char>(ch)) + "': " + ft_reason(e));
    FT_GlyphSlot g = ft.face->glyph;
    if (g->format != FT_GLYPH_FORMAT_OUTLINE) throw RenderError(bad + "a glyph is not an outline");
    // A glyph larger than the atlas is refused before it is rendered (a hostile font could ask
    // FreeType for a bitmap of gigabytes).
    const double w = static_cast<double>(g->metrics.width) / 64.0, h = static_cast<double>(g->metrics.height) / 64.0;
    if (!(w >= 0 && h >= 0 && w < side - 2 && h < side - 2))
      throw RenderError(bad + "glyph of '" + std::string(1, static_cast<char>(ch)) + "' is larger than the atlas");
    if (const FT_Error e = FT_Render_Glyph(g, FT_RENDER_MODE_NORMAL))
      throw RenderError(bad + "glyph of '" + std::string(1, static_cast<char>(ch)) + "': " + ft_reason(e));
    const FT_Bitmap& bm = g->bitmap;
    if (bm.width > 0 && bm.rows > 0 && bm.pixel_mode != FT_PIXEL_MODE_GRAY)
      throw RenderError(bad + "unexpected bitmap format");
    const int bw = static_cast<int>(bm.width), bh = static_cast<int>(bm.rows);
    if (bw > side - 2 || bh > side - 2) throw RenderError(bad + "a glyph is larger than the atlas");
    if (pen_x + bw + 1 >= side) {  // next row, as stbtt_BakeFontBitmap packs
      pen_x = 1;
      pen_y += row_h + 1;
      row_h = 0;
    }
    if (pen_y + bh + 1 >= side)
      throw RenderError(bad + "its glyphs do not fit a " + std::to_string(side) + " px atlas at " +
                        std::to_string(static_cast<int>(pixel_height)) + " px");
    for (int r = 0; r < bh; ++r) {
      const unsigned char* src = bm.buffer + static_cast<std::ptrdiff_t>(r) * bm.pitch;  // pitch < 0: bottom-up
      if (bm.pitch < 0) src = bm.buffer + static_cast<std::ptrdiff_t>(bh - 1 - r) * -bm.pitch;
      std::memcpy(&a.pixels[static_cast<std::size_t>(pen_y + r) * static_cast<std::size_t>(side) +
                            static_cast<std::size_t>(pen_x)],
                  src, static_cast<std::size_t>(bw));
    }
    AtlasGlyph& out = a.glyphs[static_cast<std::size_t>(i)];
    out.x0 = static_cast<std::uint16_t>(pen_x);
    out.y0 = static_cast<std::uint16_t>(pen_y);
    out.x1 = static_cast<std::uint16_t>(pen_x + bw);
    out.y1 = static_cast<std::uint16_t>(pen_y + bh);
    out.xoff = static_cast<float>(g->bitmap_left);
    out.yoff = -static_cast<float>(g->bitmap_top);
    out.xadvance = static_cast<float>(g->advance.x) / 64.0f;
    if (!std::isfinite(out.xadvance) || std::fabs(out.xadvance) > static_cast<float>(side))
      throw RenderError(bad + "implausible glyph advance");
    pen_x += bw + 1;
    row_h = std::max(row_h, bh);
  }
  if (missing > FontAtlas::kCharCount / 2) throw RenderError(bad + "it has no glyphs for most ASCII characters");
  return a;
}

std::vector<std::uint8_t> read_font_file(const std::filesystem::path& path, const std::string& hint) {
  if (const std::string why = sim::path_problem("overlay font", path.string()); !why.empty())
    throw RenderError(why + " (" + hint + ")");
  std::string bytes;
  try {
    bytes = sim::read_input_file(path, "overlay font", sim::kFontFileLimit);
  } catch (const sim::InputFileError& e) {
    throw RenderError(std::string(e.what()) + " (" + hint + ")");
  }
  return {bytes.begin(), bytes.end()};
}

}  // namespace shoal::render
