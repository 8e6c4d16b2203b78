// The caption font: text size, pixels only inside the text's box, glyph orientation and scale,
// clipping at the borders, the placeholder for bytes without a glyph, the caption strip.
#include <gtest/gtest.h>

#include <set>
#include <string>
#include <vector>

#include "data/bitmap_font.hpp"
#include "engine/error.hpp"

namespace epc::data::test {
namespace {

const RGB8 kRed{255, 0, 0};

ImageRGB filled(int w, int h, uint8_t value) {
  ImageRGB im;
  im.width = w;
  im.height = h;
  im.rgb.assign(size_t(w) * size_t(h) * 3, value);
  return im;
}
RGB8 at(const ImageRGB& im, int x, int y) {
  const uint8_t* p = &im.rgb[(size_t(y) * size_t(im.width) + size_t(x)) * 3];
  return {p[0], p[1], p[2]};
}
// One character drawn at scale 1 on black, as rows of '#' (set) and '.' (clear).
std::vector<std::string> rendered(char c) {
  ImageRGB im = filled(kGlyphWidth, kGlyphHeight, 0);
  draw_text(im, 0, 0, std::string(1, c), 1, {255, 255, 255});
  std::vector<std::string> rows;
  for (int y = 0; y < kGlyphHeight; ++y) {
    std::string row;
    for (int x = 0; x < kGlyphWidth; ++x) row += at(im, x, y)[0] ? '#' : '.';
    rows.push_back(row);
  }
  return rows;
}

TEST(BitmapFont, TextSize) {
  EXPECT_EQ(text_size("ab", 1).width, 11);
  EXPECT_EQ(text_size("ab", 1).height, 8);
  EXPECT_EQ(text_size("mask S", 3).width, 105);
  EXPECT_EQ(text_size("mask S", 3).height, 24);
  EXPECT_EQ(text_size("", 2).width, 0);
  EXPECT_EQ(text_size("", 2).height, 0);
  EXPECT_THROW(text_size("a", 0), Error);
  ImageRGB im = filled(4, 4, 0);
  EXPECT_THROW(draw_text(im, 0, 0, "a", -1, kRed), Error);
}

TEST(BitmapFont, GlyphsAreUprightAndDescendBelowTheBaseline) {
  EXPECT_EQ(rendered('F'), (std::vector<std::string>{"#####", "#....", "#....", "####.", "#....", "#....", "#....",
                                                     "....."}));
  EXPECT_EQ(rendered('_'), (std::vector<std::string>{".....", ".....", ".....", ".....", ".....", ".....", ".....",
                                                     "#####"}));
  EXPECT_EQ(rendered('p')[7], "#....");
}

TEST(BitmapFont, EveryPrintableCharacterHasItsOwnVisibleGlyph) {
  std::set<std::vector<std::string>> seen;
  for (char c = 33; c < 127; ++c) {
    const auto g = rendered(c);
    EXPECT_NE(g, rendered(' ')) << "'" << c << "' draws nothing";
    EXPECT_TRUE(seen.insert(g).second) << "'" << c << "' looks like another character";
  }
}

TEST(BitmapFont, DrawnStringChangesOnlyPixelsInsideItsBox) {
  const std::string text = "flow F t->t+1";
  const int x0 = 3, y0 = 5, scale = 2;
  const TextBox box = text_size(text, scale);
  ImageRGB im = filled(box.width + 10, box.height + 12, 40);
  draw_text(im, x0, y0, text, scale, kRed);
  std::vector<int> per_glyph(text.size(), 0);
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      const RGB8 p = at(im, x, y);
      const bool inside = x >= x0 && x < x0 + box.width && y >= y0 && y < y0 + box.height;
      if (!inside) {
        ASSERT_EQ(p, (RGB8{40, 40, 40})) << "changed outside the box at " << x << "," << y;
      } else if (p != RGB8{40, 40, 40}) {
        ASSERT_EQ(p, kRed) << x << "," << y;
        const int cell = (x - x0) / (kGlyphAdvance * scale);
        EXPECT_LT((x - x0) % (kGlyphAdvance * scale), kGlyphWidth * scale) << "pixel in the gap between glyphs";
        ++per_glyph[size_t(cell)];
      }
    }
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] != ' ') {
      EXPECT_GT(per_glyph[i], 0) << "'" << text[i] << "' drew nothing";
    }
  }
  // Scale s: each font pixel is an s x s block of the scale-1 drawing.
  ImageRGB one = filled(box.width, box.height, 40);
  draw_text(one, 0, 0, text, 1, kRed);
  for (int y = 0; y < box.height; ++y)
    for (int x = 0; x < box.width; ++x)
      ASSERT_EQ(at(im, x0 + x, y0 + y), at(one, x / scale, y / scale)) << x << "," << y;
}

TEST(BitmapFont, TextIsClippedAtTheBorders) {
  // A 12x8 window onto a large canvas at (14, 13): the window's drawing is the canvas's there,
  // with the text starting left of and above the window and ending past its right border.
  const std::string text = "clip_me!";
  ImageRGB canvas = filled(80, 40, 90);
  draw_text(canvas, 10, 10, text, 2, kRed);
  ImageRGB window = filled(12, 8, 90);
  draw_text(window, 10 - 14, 10 - 13, text, 2, kRed);
  for (int y = 0; y < window.height; ++y)
    for (int x = 0; x < window.width; ++x) ASSERT_EQ(at(window, x, y), at(canvas, x + 14, y + 13)) << x << "," << y;
  // Wholly outside, or into an empty image: nothing happens.
  const ImageRGB before = window;
  for (const auto& [x, y] : std::vector<std::pair<int, int>>{{-1000, 0}, {1000, 0}, {0, -1000}, {0, 1000}, {12, 8}})
    draw_text(window, x, y, text, 3, kRed);
  EXPECT_EQ(window.rgb, before.rgb);
  ImageRGB empty;
  draw_text(empty, 0, 0, text, 1, kRed);
  draw_caption(empty, -5, -5, text, 2);
  EXPECT_TRUE(empty.rgb.empty());
}

TEST(BitmapFont, BytesWithoutAGlyphDrawAHollowBox) {
  const std::vector<std::string> box{"#####", "#...#", "#...#", "#...#", "#...#", "#...#", "#####", "....."};
  for (char c : {'\t', '\n', '\x7f', '\xc3', '\x80'}) EXPECT_EQ(rendered(c), box) << int(c);
  // Each byte of a UTF-8 sequence is one box.
  EXPECT_EQ(text_size("t\xe2\x86\x92t", 1).width, 5 * kGlyphAdvance - 1);
}

TEST(BitmapFont, CaptionIsWhiteTextOnADarkenedStrip) {
  const std::string text = "mask S";
  const int x0 = 4, y0 = 3, scale = 2;
  ImageRGB im = filled(120, 40, 200);
  const TextBox strip = draw_caption(im, x0, y0, text, scale);
  const TextBox t = text_size(text, scale);
  EXPECT_EQ(strip.width, t.width + 4 * scale);
  EXPECT_EQ(strip.height, t.height + 4 * scale);
  ImageRGB text_only = filled(120, 40, 70);  // 200 darkened to 35 %
  draw_text(text_only, x0 + 2 * scale, y0 + 2 * scale, text, scale, {255, 255, 255});
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      const bool inside = x >= x0 && x < x0 + strip.width && y >= y0 && y < y0 + strip.height;
      ASSERT_EQ(at(im, x, y), (inside ? at(text_only, x, y) : RGB8{200, 200, 200})) << x << "," << y;
    }
}

}  // namespace
}  // namespace epc::data::test
