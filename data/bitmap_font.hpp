#pragma once
// A small bitmap font for captions drawn into images (the panel labels of the training summary,
// train/summary.hpp): one glyph for each printable ASCII character (32..126), 5 pixels wide and
// 8 high (7 above the baseline, 1 below for the descenders of g j p q y , _), advanced 6 pixels.
// Each font pixel is drawn as a scale x scale block. No font library in the build, so the glyphs
// are data in bitmap_font.cpp.
#include <string_view>

#include "data/colormaps.hpp"
#include "data/kitti_io.hpp"

namespace epc::data {

inline constexpr int kGlyphWidth = 5, kGlyphHeight = 8, kGlyphAdvance = 6;

struct TextBox {
  int width = 0, height = 0;
};

// The box that draw_text fills at `scale`: (6 n - 1) x 8 font pixels for n characters, times
// scale (0 x 0 for empty text).
TextBox text_size(std::string_view text, int scale);

// Draws text with the top-left corner of its box at (x, y): the glyph pixels become `color`, all
// other pixels stay as they are. Anything outside the image is clipped (x and y may be negative
// or past the border). Each byte is one glyph; a byte without one (a control character, a byte of
// a UTF-8 sequence) draws as a hollow box, so that a missing glyph shows. Error if scale < 1.
void draw_text(ImageRGB& image, int x, int y, std::string_view text, int scale, RGB8 color);

// A caption with the top-left corner of its strip at (x, y): white text on the image darkened to
// 35 % (a dark strip that still shows what lies under it), 2 * scale pixels of strip around the
// text; clipped like draw_text. Returns the strip's size (before clipping).
TextBox draw_caption(ImageRGB& image, int x, int y, std::string_view text, int scale);

}  // namespace epc::data
