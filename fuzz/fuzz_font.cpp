// libFuzzer target: bytes -> the overlay's font atlas (render::bake_font, FreeType), the path every
// SHOAL_FONT file takes. A RenderError is the expected outcome of bad input (its message must be
// one line naming the input); anything else (another exception, a crash, a sanitizer report, an
// atlas whose glyph boxes leave the atlas) is a bug.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <span>
#include <string>
#include <string_view>

#include "render/font_atlas.hpp"
#include "render/render_error.hpp"

using namespace shoal;

namespace {

[[noreturn]] void broken(const std::string& what) {
  std::fprintf(stderr, "fuzz_font: invariant broken: %s\n", what.c_str());
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  constexpr int kSide = 512;
  try {
    const render::FontAtlas a = render::bake_font(std::span<const std::uint8_t>(data, size), 20.0f, kSide, "fuzz.ttf");
    if (a.side != kSide || a.pixels.size() != static_cast<std::size_t>(kSide) * kSide) broken("atlas size");
    for (const render::AtlasGlyph& g : a.glyphs)
      if (g.x0 > g.x1 || g.y0 > g.y1 || g.x1 > kSide || g.y1 > kSide) broken("a glyph box leaves the atlas");
    float x = 0, y = 20;
    render::GlyphQuad q{};
    for (char c = ' '; c <= '~'; ++c)
      if (!a.quad(c, &x, &y, &q)) broken("no quad for a printable character");
  } catch (const render::RenderError& e) {
    const std::string_view m = e.what();
    for (const char c : m)
      if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) broken("control character in error: " + std::string(m));
    if (m.find("fuzz.ttf") == std::string_view::npos) broken("error names no input: " + std::string(m));
  }
  return 0;
}
