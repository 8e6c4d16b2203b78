// The data readers on hostile bytes: the inputs fuzzing found (fuzz/, docs/reliability.md), each
// written from a short byte string, and headers declaring absurd sizes. Every one must be an
// epc::Error naming the file, with the file's bytes quoted escaped.
#include <gtest/gtest.h>

#include <array>
#include <cstring>

#include "data/calibration.hpp"
#include "data/datasets.hpp"
#include "data/kitti_io.hpp"
#include "tests/data/data_test_util.hpp"

namespace epc::data::test {
namespace {

using namespace std::string_literals;

// The message of the Error that f throws; a failure if it throws none.
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "no error";
  return {};
}

// The message names the file, holds `needle`, and no raw byte of the input.
void expect_clean(const std::string& msg, const fs::path& file, const std::string& needle) {
  EXPECT_NE(msg.find(file.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find(needle), std::string::npos) << msg;
  for (const char c : msg) EXPECT_TRUE(c >= 0x20 && c < 0x7f) << "raw byte " << int(uint8_t(c)) << " in: " << msg;
}

TEST(HostileInputs, CalibrationValuesWithRawBytes) {
  ScratchDir dir;
  // fuzz_calib_cam_to_cam: a control byte inside a number.
  const fs::path cam = dir / "calib_cam_to_cam.txt";
  write_text(cam, "S_rect_03: 1.242000e+03 3.7\x15" "0000e+02\n");
  expect_clean(error_of([&] { (void)read_calib_cam_to_cam(cam); }), cam, "'3.7\\x150000e+02' is not a number");
  // fuzz_calib_velo_to_cam: bytes that are not UTF-8.
  const fs::path velo = dir / "calib_velo_to_cam.txt";
  write_text(velo, "calib_time: 15-Mar-2012 11:37:16\nR: -2\xc6\xc6.035826e-03\n");
  expect_clean(error_of([&] { (void)read_calib_rigid(velo); }), velo, "'-2\\xc6\\xc6.035826e-03' is not a number");
  // fuzz_calib_object: the same in the object format, and in a key.
  const fs::path obj = dir / "000000.txt";
  write_text(obj, "P0: 0.0000000000\xcb\xcf" "e+00\n");
  expect_clean(error_of([&] { (void)read_object_calib(obj); }), obj, "'0.0000000000\\xcb\\xcfe+00'");
  write_text(obj, "P\x1b[2J: 1\nP\x1b[2J: 2\n");
  expect_clean(error_of([&] { (void)read_object_calib(obj); }), obj, "key 'P\\x1b[2J' repeated");
}

TEST(HostileInputs, CalibrationImageSizeBeyondTheImageLimit) {
  // S_rect sizes the depth maps made from Velodyne scans: 1e300 was converted to int (undefined),
  // 1e5 x 1e5 allocated 40 GB.
  ScratchDir dir;
  const fs::path cam = dir / "calib_cam_to_cam.txt";
  write_text(cam, "S_rect_02: 1e300 375\n");
  const CamToCamCalib c{read_calib_file(cam)};
  expect_clean(error_of([&] { (void)c.S_rect(2); }), cam, "S_rect_02 is 1e+300x375, beyond the limit of 32768 pixels a side");
  write_text(cam, "S_rect_02: 100000 100000\n");
  const CamToCamCalib d{read_calib_file(cam)};
  expect_clean(error_of([&] { (void)d.S_rect(2); }), cam, "S_rect_02 is 100000x100000");
}

TEST(HostileInputs, SplitLinesWithRawBytes) {
  ScratchDir dir;
  // fuzz_split_file: a path token cut by 0xff bytes.
  const fs::path split = dir / "split.txt";
  write_text(split, "2011_09_26/2011_00000000001.pn\xff\xff\xffg x y\n");
  expect_clean(error_of([&] { (void)read_kitti_split(split); }), split, "'2011_09_26/2011_00000000001.pn\\xff\\xff\\xffg x y'");
  write_text(split, "2011_09_26/2011_09_26_drive_0023_sync 3 \x07\n");
  expect_clean(error_of([&] { (void)read_kitti_split(split); }), split, "side '\\x07'");
}

TEST(HostileInputs, PoseLinesWithRawBytes) {
  ScratchDir dir;
  // fuzz_eval_pose: a poses.txt token of one byte 0x93.
  const fs::path poses = dir / "poses.txt";
  write_text(poses, "\x93 0 0 0 0 1 0 0 0 0 1 0\n");
  expect_clean(error_of([&] { (void)read_kitti_poses(poses); }), poses, "'\\x93' is not a number");
}

// ---- images whose headers declare absurd sizes ----

uint32_t crc32(const uint8_t* p, size_t n) {
  uint32_t c = 0xffffffffu;
  for (size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
  }
  return ~c;
}

void put_be32(std::vector<uint8_t>& b, size_t at, uint32_t v) {
  for (int i = 0; i < 4; ++i) b[at + size_t(i)] = uint8_t(v >> (24 - 8 * i));
}

// A valid 4x4 PNG whose IHDR then says width x height (CRC fixed, so only the size is wrong).
std::vector<uint8_t> png_declaring(const fs::path& file, uint32_t width, uint32_t height) {
  write_png_rgb(file, pattern_image(4, 4, 1));
  std::vector<uint8_t> b = read_bytes(file);
  // 8-byte signature, then IHDR: length (4), "IHDR" (4), width (4), height (4), 5 bytes, CRC.
  EXPECT_EQ(std::memcmp(b.data() + 12, "IHDR", 4), 0);
  put_be32(b, 16, width);
  put_be32(b, 20, height);
  put_be32(b, 29, crc32(b.data() + 12, 17));
  write_bytes(file, b);
  return b;
}

TEST(HostileInputs, PngOf100000x100000IsRejectedBeforeDecoding) {
  ScratchDir dir;
  const fs::path f = dir / "huge.png";
  png_declaring(f, 100000, 100000);
  expect_clean(error_of([&] { (void)read_png_rgb(f); }), f, "declares a 100000x100000 image, beyond the limit");
  expect_clean(error_of([&] { (void)read_png_size(f); }), f, "100000x100000");
  expect_clean(error_of([&] { (void)read_kitti_scalar_png(f); }), f, "100000x100000");
}

TEST(HostileInputs, PngLargerThanItsBytesCanHoldIsRejected) {
  ScratchDir dir;
  const fs::path f = dir / "bomb.png";
  const auto bytes = png_declaring(f, 30000, 30000);  // 2.7 GB of rows in ~100 bytes
  expect_clean(error_of([&] { (void)read_png_rgb(f); }), f,
               "30000x30000 image (2700030000 bytes of rows), more than its " + std::to_string(bytes.size()) + " bytes");
}

// A valid 16x16 JPEG with its SOF marker's size (and, given, the marker) replaced.
std::vector<uint8_t> jpeg_declaring(const fs::path& file, uint16_t width, uint16_t height, uint8_t sof = 0xC0) {
  write_jpeg_rgb(file, pattern_image(16, 16, 2));
  std::vector<uint8_t> b = read_bytes(file);
  for (size_t i = 2; i + 9 < b.size(); ++i)
    if (b[i] == 0xFF && b[i + 1] == 0xC0) {  // SOF0: FF C0, length (2), precision (1), height (2), width (2)
      b[i + 1] = sof;
      b[i + 5] = uint8_t(height >> 8), b[i + 6] = uint8_t(height);
      b[i + 7] = uint8_t(width >> 8), b[i + 8] = uint8_t(width);
      write_bytes(file, b);
      return b;
    }
  ADD_FAILURE() << "no SOF0 marker";
  return b;
}

TEST(HostileInputs, JpegDeclaringAbsurdSizesIsRejectedBeforeDecoding) {
  ScratchDir dir;
  const fs::path f = dir / "huge.jpg";
  jpeg_declaring(f, 60000, 60000);
  expect_clean(error_of([&] { (void)read_jpeg_rgb(f); }), f, "declares a 60000x60000 image, beyond the limit");
  const auto bytes = jpeg_declaring(f, 20000, 20000);
  expect_clean(error_of([&] { (void)read_jpeg_rgb(f); }), f,
               "20000x20000 image, more than its " + std::to_string(bytes.size()) + " bytes can hold");
  jpeg_declaring(f, 16, 16, 0xC9);  // SOF9: arithmetic coding
  expect_clean(error_of([&] { (void)read_jpeg_rgb(f); }), f, "arithmetic-coded JPEG is not supported");
}

}  // namespace
}  // namespace epc::data::test
