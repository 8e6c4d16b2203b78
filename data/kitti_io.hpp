#pragma once
// KITTI file formats, exactly as the KITTI devkits define them. Every reader throws
// epc::Error naming the file (and the line, for text formats) on anything malformed.
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace epc::data {

// 8-bit RGB image, row-major, interleaved (r, g, b per pixel).
struct ImageRGB {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;
};
// An all-black width x height image.
inline ImageRGB black_image(int width, int height) {
  return {width, height, std::vector<uint8_t>(size_t(width) * size_t(height) * 3, 0)};
}
ImageRGB read_png_rgb(const std::filesystem::path& file);  // grey or RGBA PNGs are converted
void write_png_rgb(const std::filesystem::path& file, const ImageRGB& image);

// Disparity (pixels) or depth (metres) map: uint16 PNG, value / 256, 0 = invalid (stored as 0).
struct ScalarMap {
  int width = 0, height = 0;
  std::vector<float> values;  // row-major; 0 where invalid
};
ScalarMap read_kitti_scalar_png(const std::filesystem::path& file);
void write_kitti_scalar_png(const std::filesystem::path& file, const ScalarMap& map);  // rounds to 1/256

// Optical flow: 3-channel uint16 PNG; u = (R - 2^15) / 64, v = (G - 2^15) / 64, valid = B > 0.
struct FlowMap {
  int width = 0, height = 0;
  std::vector<float> u, v;      // row-major, pixels
  std::vector<uint8_t> valid;   // 1 valid, 0 invalid
};
FlowMap read_kitti_flow_png(const std::filesystem::path& file);
void write_kitti_flow_png(const std::filesystem::path& file, const FlowMap& flow);

// KITTI 2015 obj_map: 8-bit (or 16-bit) PNG, 0 = background, > 0 = object id.
struct LabelMap {
  int width = 0, height = 0;
  std::vector<uint16_t> labels;
};
LabelMap read_obj_map_png(const std::filesystem::path& file);
void write_obj_map_png(const std::filesystem::path& file, const LabelMap& map);

// Camera poses in KITTI odometry format: one line per frame, the first 3 rows of the 4x4
// camera-to-world matrix, row-major (12 numbers). Read as they are (not re-orthonormalised).
std::vector<Eigen::Isometry3d> read_kitti_poses(const std::filesystem::path& file);
void write_kitti_poses(const std::filesystem::path& file, const std::vector<Eigen::Isometry3d>& poses);

// Additions to the interface above.

// zlib level (0..9) used by every PNG writer in epc::data; default 6 (zlib's default). Lower is
// faster and larger; the decoded values are the same at every level. Process-wide.
void set_png_compression_level(int level);
int png_compression_level();

// By extension: .png as read_png_rgb, .jpg / .jpeg as read_jpeg_rgb; anything else is an
// Error naming the file.
ImageRGB read_image_rgb(const std::filesystem::path& file);

// JPEG (libjpeg-turbo): grey is expanded to RGB, CMYK refused; a truncated or corrupt file is
// an Error (libjpeg's warnings count as errors), not a partly grey image.
ImageRGB read_jpeg_rgb(const std::filesystem::path& file);
void write_jpeg_rgb(const std::filesystem::path& file, const ImageRGB& image, int quality = 95);

// Width and height from the PNG header only (no decoding): for checks at indexing time.
std::array<int, 2> read_png_size(const std::filesystem::path& file);

}  // namespace epc::data
