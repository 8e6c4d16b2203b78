#include "data/bitmap_font.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <string>

#include "engine/error.hpp"

namespace epc::data {
namespace {

// The glyphs as a font sheet: each block lists its characters, then the 8 rows of their glyphs
// side by side, one space between glyphs; '#' is a set pixel, '.' a clear one.
struct Sheet {
  std::string_view chars;
  std::array<std::string_view, kGlyphHeight> rows;
};

constexpr Sheet kSheets[] = {
    {" !\"#$%&'()*+",
     {"..... ..#.. .#.#. .#.#. ..#.. ##... .##.. ..#.. ...#. .#... ..... .....",
      "..... ..#.. .#.#. .#.#. .#### ##..# #..#. ..#.. ..#.. ..#.. ..#.. ..#..",
      "..... ..#.. ..... ##### #.#.. ...#. #.#.. ..... .#... ...#. #.#.# ..#..",
      "..... ..#.. ..... .#.#. .###. ..#.. .#... ..... .#... ...#. .###. #####",
      "..... ..#.. ..... ##### ..#.# .#... #.#.# ..... .#... ...#. #.#.# ..#..",
      "..... ..... ..... .#.#. ####. #..## #..#. ..... ..#.. ..#.. ..#.. ..#..",
      "..... ..#.. ..... .#.#. ..#.. ...## .##.# ..... ...#. .#... ..... .....",
      "..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ....."}},
    {",-./01234567",
     {"..... ..... ..... ..... .###. ..#.. .###. ##### ...#. ##### ..##. #####",
      "..... ..... ..... ....# #...# .##.. #...# ...#. ..##. #.... .#... ....#",
      "..... ..... ..... ...#. #..## ..#.. ....# ..#.. .#.#. ####. #.... ...#.",
      "..... ##### ..... ..#.. #.#.# ..#.. ...#. ...#. #..#. ....# ####. ..#..",
      "..... ..... ..... .#... ##..# ..#.. ..#.. ....# ##### ....# #...# .#...",
      ".##.. ..... .##.. #.... #...# ..#.. .#... #...# ...#. #...# #...# .#...",
      "..#.. ..... .##.. ..... .###. .###. ##### .###. ...#. .###. .###. .#...",
      ".#... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ....."}},
    {"89:;<=>?@ABC",
     {".###. .###. ..... ..... ...#. ..... .#... .###. .###. .###. ####. .###.",
      "#...# #...# .##.. .##.. ..#.. ..... ..#.. #...# #...# #...# #...# #...#",
      "#...# #...# .##.. .##.. .#... ##### ...#. ....# ....# #...# #...# #....",
      ".###. .#### ..... ..... #.... ..... ....# ...#. .##.# ##### ####. #....",
      "#...# ....# .##.. .##.. .#... ##### ...#. ..#.. #.#.# #...# #...# #....",
      "#...# ...#. .##.. ..#.. ..#.. ..... ..#.. ..... #.#.# #...# #...# #...#",
      ".###. .##.. ..... .#... ...#. ..... .#... ..#.. .###. #...# ####. .###.",
      "..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ....."}},
    {"DEFGHIJKLMNO",
     {"###.. ##### ##### .###. #...# .###. ..### #...# #.... #...# #...# .###.",
      "#..#. #.... #.... #...# #...# ..#.. ...#. #..#. #.... ##.## #...# #...#",
      "#...# #.... #.... #.... #...# ..#.. ...#. #.#.. #.... #.#.# ##..# #...#",
      "#...# ####. ####. #.### ##### ..#.. ...#. ##... #.... #.#.# #.#.# #...#",
      "#...# #.... #.... #...# #...# ..#.. ...#. #.#.. #.... #...# #..## #...#",
      "#..#. #.... #.... #...# #...# ..#.. #..#. #..#. #.... #...# #...# #...#",
      "###.. ##### #.... .#### #...# .###. .##.. #...# ##### #...# #...# .###.",
      "..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ....."}},
    {"PQRSTUVWXYZ[",
     {"####. .###. ####. .#### ##### #...# #...# #...# #...# #...# ##### .###.",
      "#...# #...# #...# #.... ..#.. #...# #...# #...# #...# #...# ....# .#...",
      "#...# #...# #...# #.... ..#.. #...# #...# #...# .#.#. .#.#. ...#. .#...",
      "####. #...# ####. .###. ..#.. #...# #...# #.#.# ..#.. ..#.. ..#.. .#...",
      "#.... #.#.# #.#.. ....# ..#.. #...# #...# #.#.# .#.#. ..#.. .#... .#...",
      "#.... #..#. #..#. ....# ..#.. #...# .#.#. #.#.# #...# ..#.. #.... .#...",
      "#.... .##.# #...# ####. ..#.. .###. ..#.. .#.#. #...# ..#.. ##### .###.",
      "..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ..... ....."}},
    {"\\]^_`abcdefg",
     {"..... .###. ..#.. ..... .#... ..... #.... ..... ....# ..... ..##. .....",
      "#.... ...#. .#.#. ..... ..#.. ..... #.... ..... ....# ..... .#..# .....",
      ".#... ...#. #...# ..... ..... .###. ####. .###. .#### .###. .#... .####",
      "..#.. ...#. ..... ..... ..... ....# #...# #.... #...# #...# ###.. #...#",
      "...#. ...#. ..... ..... ..... .#### #...# #.... #...# ##### .#... #...#",
      "....# ...#. ..... ..... ..... #...# #...# #...# #...# #.... .#... .####",
      "..... .###. ..... ..... ..... .#### ####. .###. .#### .###. .#... ....#",
      "..... ..... ..... ##### ..... ..... ..... ..... ..... ..... ..... .###."}},
    {"hijklmnopqrs",
     {"#.... ..#.. ...#. #.... .##.. ..... ..... ..... ..... ..... ..... .....",
      "#.... ..... ..... #.... ..#.. ..... ..... ..... ..... ..... ..... .....",
      "#.##. .##.. ..##. #..#. ..#.. ##.#. #.##. .###. ####. .#### #.##. .####",
      "##..# ..#.. ...#. #.#.. ..#.. #.#.# ##..# #...# #...# #...# ##..# #....",
      "#...# ..#.. ...#. ##... ..#.. #.#.# #...# #...# #...# #...# #.... .###.",
      "#...# ..#.. ...#. #.#.. ..#.. #.#.# #...# #...# ####. .#### #.... ....#",
      "#...# .###. #..#. #..#. .###. #.#.# #...# .###. #.... ....# #.... ####.",
      "..... ..... .##.. ..... ..... ..... ..... ..... #.... ....# ..... ....."}},
    {"tuvwxyz{|}~",
     {".#... ..... ..... ..... ..... ..... ..... ...#. ..#.. .#... .....",
      ".#... ..... ..... ..... ..... ..... ..... ..#.. ..#.. ..#.. .....",
      "###.. #...# #...# #...# #...# #...# ##### ..#.. ..#.. ..#.. .#...",
      ".#... #...# #...# #...# .#.#. #...# ...#. .#... ..#.. ...#. #.#.#",
      ".#... #...# #...# #.#.# ..#.. #...# ..#.. ..#.. ..#.. ..#.. ...#.",
      ".#..# #..## .#.#. #.#.# .#.#. .#### .#... ..#.. ..#.. ..#.. .....",
      "..##. .##.# ..#.. .#.#. #...# ....# ##### ...#. ..#.. .#... .....",
      "..... ..... ..... ..... ..... .###. ..... ..... ..... ..... ....."}},
};

// Drawn for a byte without a glyph.
constexpr std::array<uint8_t, kGlyphHeight> kPlaceholder = {0x1F, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1F, 0x00};

// A glyph row per byte: bit 4 is the leftmost column.
using Glyph = std::array<uint8_t, kGlyphHeight>;

struct Font {
  std::array<Glyph, 128> glyphs{};
  std::array<bool, 128> defined{};
};

// Parsed at compile time: a malformed sheet (a row of the wrong length, a character other than
// '#' or '.', a glyph defined twice, a printable character without a glyph) does not compile.
consteval Font parse_sheets() {
  Font font;
  for (const Sheet& sheet : kSheets) {
    for (std::string_view row : sheet.rows)
      if (row.size() != sheet.chars.size() * kGlyphAdvance - 1)
        throw "font sheet: a row's length does not match its characters";
    for (size_t i = 0; i < sheet.chars.size(); ++i) {
      const auto c = static_cast<unsigned char>(sheet.chars[i]);
      if (c >= 128 || font.defined[c]) throw "font sheet: a character is not ASCII or has two glyphs";
      font.defined[c] = true;
      for (int r = 0; r < kGlyphHeight; ++r)
        for (int col = 0; col < kGlyphWidth; ++col) {
          const char p = sheet.rows[size_t(r)][i * kGlyphAdvance + size_t(col)];
          if (p != '#' && p != '.') throw "font sheet: a pixel is neither '#' nor '.'";
          if (p == '#') font.glyphs[c][size_t(r)] = uint8_t(font.glyphs[c][size_t(r)] | (0x10 >> col));
        }
    }
  }
  for (int c = 32; c < 127; ++c)
    if (!font.defined[size_t(c)]) throw "font sheet: a printable ASCII character has no glyph";
  return font;
}

constexpr Font kFont = parse_sheets();

const Glyph& glyph(char ch) {
  const auto c = static_cast<unsigned char>(ch);
  return c < 128 && kFont.defined[c] ? kFont.glyphs[c] : kPlaceholder;
}

void check_scale(int scale) {
  if (scale < 1) throw Error("bitmap font: scale " + std::to_string(scale) + " (must be >= 1)");
}

// Applies f(pixel) to every pixel of the rectangle [x0, x1) x [y0, y1) that lies in the image.
template <class F>
void for_each_pixel(ImageRGB& image, int x0, int y0, int x1, int y1, F f) {
  x0 = std::max(x0, 0);
  y0 = std::max(y0, 0);
  x1 = std::min(x1, image.width);
  y1 = std::min(y1, image.height);
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) f(&image.rgb[(size_t(y) * size_t(image.width) + size_t(x)) * 3]);
}

}  // namespace

TextBox text_size(std::string_view text, int scale) {
  check_scale(scale);
  if (text.empty()) return {};
  return {(int(text.size()) * kGlyphAdvance - 1) * scale, kGlyphHeight * scale};
}

void draw_text(ImageRGB& image, int x, int y, std::string_view text, int scale, RGB8 color) {
  check_scale(scale);
  for (size_t i = 0; i < text.size(); ++i) {
    const int gx = x + int(i) * kGlyphAdvance * scale;
    if (gx >= image.width) break;
    if (gx + kGlyphWidth * scale <= 0) continue;
    const Glyph& g = glyph(text[i]);
    for (int r = 0; r < kGlyphHeight; ++r)
      for (int col = 0; col < kGlyphWidth; ++col)
        if (g[size_t(r)] & (0x10 >> col)) {
          const int px = gx + col * scale, py = y + r * scale;
          for_each_pixel(image, px, py, px + scale, py + scale,
                         [&](uint8_t* p) { std::copy(color.begin(), color.end(), p); });
        }
  }
}

TextBox draw_caption(ImageRGB& image, int x, int y, std::string_view text, int scale) {
  const TextBox t = text_size(text, scale);
  const int margin = 2 * scale;
  const TextBox strip{t.width + 2 * margin, t.height + 2 * margin};
  for_each_pixel(image, x, y, x + strip.width, y + strip.height, [](uint8_t* p) {
    for (int c = 0; c < 3; ++c) p[c] = uint8_t((int(p[c]) * 35 + 50) / 100);
  });
  draw_text(image, x + margin, y + margin, text, scale, {255, 255, 255});
  return strip;
}

}  // namespace epc::data
