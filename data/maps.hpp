#pragma once
// Planar float maps on the host (depth, flow, masks, 3-D motion) and their resampling from the
// network size back to the original image size. Pixel-centre convention of docs/data.md:
// destination pixel x reads source position (x + 0.5) * W_src / W_dst - 0.5.
#include <cstddef>
#include <vector>

namespace epc::data {

struct Map {
  int width = 0, height = 0, channels = 1;
  std::vector<float> data;  // [channels][height][width]

  Map() = default;
  Map(int w, int h, int c = 1) : width(w), height(h), channels(c), data(size_t(w) * size_t(h) * size_t(c), 0.0f) {}
  size_t plane() const { return size_t(width) * size_t(height); }
  float& at(int c, int y, int x) { return data[size_t(c) * plane() + size_t(y) * size_t(width) + size_t(x)]; }
  float at(int c, int y, int x) const { return data[size_t(c) * plane() + size_t(y) * size_t(width) + size_t(x)]; }
};

// Bilinear (align_corners = false, edges clamped), every channel.
Map resize_bilinear(const Map& map, int width, int height);

// For maps where 0 marks an invalid pixel (warped depth): bilinear over the valid taps only,
// renormalised; a pixel is invalid (0) where valid taps carry less than half the weight.
Map resize_valid(const Map& map, int width, int height);

// Optical flow [2,H,W] to another size: bilinear, u scaled by width / W, v by height / H.
Map resize_flow(const Map& flow, int width, int height);

}  // namespace epc::data
