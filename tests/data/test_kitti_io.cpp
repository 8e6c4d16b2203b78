// KITTI codecs on the real samples: known facts, bit-exact round trips, and every bad input
// giving an Error that names the file.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>

#include "data/kitti_io.hpp"
#include "data/png_codec.hpp"
#include "tests/data/data_test_util.hpp"

namespace epc::data::test {
namespace {

struct MapFacts {
  double valid_fraction = 0;
  float lo = 0, hi = 0;
};
MapFacts facts(const ScalarMap& m) {
  size_t n = 0;
  float lo = 1e30f, hi = 0;
  for (float v : m.values)
    if (v > 0) {
      ++n;
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  return {double(n) / double(m.values.size()), lo, hi};
}

TEST(KittiIo, RawImagesAre1242x375Rgb) {
  for (int f = 0; f < 7; ++f)
    for (bool right : {false, true}) {
      const ImageRGB img = read_png_rgb(raw_image(f, right));
      EXPECT_EQ(img.width, 1242);
      EXPECT_EQ(img.height, 375);
      ASSERT_EQ(img.rgb.size(), size_t(1242) * 375 * 3);
      const auto [mn, mx] = std::minmax_element(img.rgb.begin(), img.rgb.end());
      EXPECT_LT(*mn, 20);  // a real photo spans the range
      EXPECT_GT(*mx, 235);
    }
  EXPECT_EQ(read_png_size(raw_image(0)), (std::array<int, 2>{1242, 375}));
}

TEST(KittiIo, Kitti2015DisparityFacts) {
  // Measured on the shared sample: valid fractions 0.20-0.23 (disp_occ_0), ranges 4.7-102 px.
  for (const char* id : {"000001", "000002", "000003"}) {
    const ScalarMap occ = read_kitti_scalar_png(kitti2015_root() / "disp_occ_0" / (std::string(id) + "_10.png"));
    const ScalarMap noc = read_kitti_scalar_png(kitti2015_root() / "disp_noc_0" / (std::string(id) + "_10.png"));
    EXPECT_EQ(occ.width, 1242);
    EXPECT_EQ(occ.height, 375);
    const MapFacts fo = facts(occ), fn = facts(noc);
    EXPECT_GT(fo.valid_fraction, 0.18) << id;
    EXPECT_LT(fo.valid_fraction, 0.26) << id;
    EXPECT_GT(fo.lo, 4.0f);
    EXPECT_LT(fo.hi, 120.0f);
    EXPECT_GT(fo.hi, 60.0f);
    // Non-occluded is a subset of all pixels, with the same values where both are valid
    // (except a few dozen pixels in each of these frames, as KITTI made them).
    EXPECT_LE(fn.valid_fraction, fo.valid_fraction);
    size_t outside = 0, differ = 0, both = 0;
    for (size_t i = 0; i < occ.values.size(); ++i) {
      if (noc.values[i] > 0 && occ.values[i] == 0) ++outside;
      if (noc.values[i] > 0 && occ.values[i] > 0) {
        ++both;
        if (noc.values[i] != occ.values[i]) ++differ;
      }
    }
    EXPECT_EQ(outside, 0u) << id;
    EXPECT_LT(double(differ), 0.001 * double(both)) << id;
    // Values are multiples of 1/256 by the format.
    for (size_t i = 0; i < occ.values.size(); i += 97) EXPECT_EQ(occ.values[i] * 256.0f, std::round(occ.values[i] * 256.0f));
  }
  const MapFacts exact = facts(read_kitti_scalar_png(kitti2015_root() / "disp_occ_0" / "000001_10.png"));
  EXPECT_NEAR(exact.valid_fraction, 0.2301, 0.0005);
  EXPECT_FLOAT_EQ(exact.lo, 4.6953125f);
  EXPECT_FLOAT_EQ(exact.hi, 78.484375f);
}

TEST(KittiIo, ProjectedVelodyneDepthFacts) {
  // README: about 4 % of pixels, 4.5 m to 79 m.
  for (int f = 0; f < 7; ++f) {
    char name[32];
    std::snprintf(name, sizeof name, "%010d.png", f);
    const ScalarMap d = read_kitti_scalar_png(raw_drive() / "proj_depth" / "velodyne_raw" / "image_02" / name);
    const MapFacts fd = facts(d);
    EXPECT_GT(fd.valid_fraction, 0.035);
    EXPECT_LT(fd.valid_fraction, 0.05);
    EXPECT_GT(fd.lo, 4.5f);
    EXPECT_LT(fd.hi, 80.0f);
  }
}

TEST(KittiIo, ObjMapLabels) {
  const std::vector<std::set<uint16_t>> expected = {{0, 2}, {0, 1}, {0, 1}};
  const char* ids[] = {"000001", "000002", "000003"};
  for (int k = 0; k < 3; ++k) {
    const LabelMap m = read_obj_map_png(kitti2015_root() / "obj_map" / (std::string(ids[k]) + "_10.png"));
    EXPECT_EQ(m.width, 1242);
    EXPECT_EQ(m.height, 375);
    const std::set<uint16_t> labels(m.labels.begin(), m.labels.end());
    EXPECT_EQ(labels, expected[size_t(k)]) << ids[k];
    const size_t fg = size_t(std::count_if(m.labels.begin(), m.labels.end(), [](uint16_t l) { return l > 0; }));
    EXPECT_GT(double(fg) / double(m.labels.size()), 0.01);
    EXPECT_LT(double(fg) / double(m.labels.size()), 0.04);
  }
}

TEST(KittiIo, RgbRoundTripIsBitExact) {
  ScratchDir tmp;
  const ImageRGB a = read_png_rgb(raw_image(3));
  write_png_rgb(tmp / "a.png", a);
  const ImageRGB b = read_png_rgb(tmp / "a.png");
  EXPECT_EQ(b.width, a.width);
  EXPECT_EQ(b.height, a.height);
  EXPECT_EQ(b.rgb, a.rgb);
  // Every compression level decodes to the same pixels.
  const int level = png_compression_level();
  set_png_compression_level(1);
  write_png_rgb(tmp / "fast.png", a);
  set_png_compression_level(level);
  EXPECT_EQ(read_png_rgb(tmp / "fast.png").rgb, a.rgb);
}

TEST(KittiIo, ScalarRoundTripIsBitExact) {
  ScratchDir tmp;
  for (const fs::path& f : {kitti2015_root() / "disp_occ_0" / "000002_10.png",
                            raw_drive() / "proj_depth" / "velodyne_raw" / "image_03" / "0000000004.png"}) {
    const ScalarMap a = read_kitti_scalar_png(f);
    write_kitti_scalar_png(tmp / "s.png", a);
    const ScalarMap b = read_kitti_scalar_png(tmp / "s.png");
    EXPECT_EQ(b.values, a.values) << f;
    // The stored integers too.
    EXPECT_EQ(png_decode(tmp / "s.png").data16, png_decode(f).data16) << f;
  }
  // Values off the 1/256 grid round to the nearest step; tiny positive values stay valid.
  ScalarMap m;
  m.width = 4;
  m.height = 1;
  m.values = {0.0f, 1.0f / 1024.0f, 10.001f, 255.99f};
  write_kitti_scalar_png(tmp / "q.png", m);
  const ScalarMap q = read_kitti_scalar_png(tmp / "q.png");
  EXPECT_EQ(q.values[0], 0.0f);
  EXPECT_EQ(q.values[1], 1.0f / 256.0f);
  EXPECT_EQ(q.values[2], 10.0f);
  EXPECT_EQ(q.values[3], 65533.0f / 256.0f);
}

TEST(KittiIo, FlowRoundTripIsBitExactAndRgbOrdered) {
  ScratchDir tmp;
  FlowMap f;
  f.width = 37;
  f.height = 11;
  const size_t n = size_t(f.width) * size_t(f.height);
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> q(-20000, 20000);
  for (size_t i = 0; i < n; ++i) {
    const bool valid = (i % 7) != 3;
    f.valid.push_back(valid ? 1 : 0);
    f.u.push_back(valid ? float(q(rng)) / 64.0f : 0.0f);
    f.v.push_back(valid ? float(q(rng)) / 64.0f : 0.0f);
  }
  f.u[0] = 1.0f;
  f.v[0] = -1.0f;
  f.valid[0] = 1;
  write_kitti_flow_png(tmp / "flow.png", f);
  const FlowMap g = read_kitti_flow_png(tmp / "flow.png");
  EXPECT_EQ(g.width, f.width);
  EXPECT_EQ(g.height, f.height);
  EXPECT_EQ(g.u, f.u);
  EXPECT_EQ(g.v, f.v);
  EXPECT_EQ(g.valid, f.valid);
  // On disk: R = u * 64 + 2^15, G = v * 64 + 2^15, B = valid (RGB order, not OpenCV's BGR).
  const PngPixels raw = png_decode(tmp / "flow.png");
  EXPECT_EQ(raw.stored.bit_depth, 16);
  EXPECT_EQ(raw.stored.channels, 3);
  EXPECT_EQ(raw.data16[0], 32768 + 64);
  EXPECT_EQ(raw.data16[1], 32768 - 64);
  EXPECT_EQ(raw.data16[2], 1);
  // write(read(file)) reproduces the file's samples.
  write_kitti_flow_png(tmp / "flow2.png", g);
  EXPECT_EQ(png_decode(tmp / "flow2.png").data16, raw.data16);
}

TEST(KittiIo, ObjMapAndPosesRoundTrip) {
  ScratchDir tmp;
  const fs::path src = kitti2015_root() / "obj_map" / "000001_10.png";
  const LabelMap a = read_obj_map_png(src);
  write_obj_map_png(tmp / "o.png", a);
  EXPECT_EQ(read_obj_map_png(tmp / "o.png").labels, a.labels);
  EXPECT_EQ(png_decode(tmp / "o.png").stored.bit_depth, 8);
  EXPECT_EQ(png_decode(tmp / "o.png").data8, png_decode(src).data8);
  LabelMap big = a;
  big.labels[5] = 1000;  // > 255: written as 16 bit
  write_obj_map_png(tmp / "o16.png", big);
  EXPECT_EQ(png_decode(tmp / "o16.png").stored.bit_depth, 16);
  EXPECT_EQ(read_obj_map_png(tmp / "o16.png").labels, big.labels);

  const std::vector<Eigen::Isometry3d> poses = read_kitti_poses(raw_drive() / "image_02" / "poses.txt");
  ASSERT_EQ(poses.size(), 474u);
  EXPECT_NEAR(poses[0](0, 0), 1.0, 1e-12);
  EXPECT_NEAR(poses[0](1, 1), 1.0, 1e-12);
  EXPECT_NEAR(poses[0](0, 3), 0.0, 1e-6);
  EXPECT_NEAR(poses[1](0, 0), 9.997620e-01, 1e-12);
  auto expect_same = [](const std::vector<Eigen::Isometry3d>& got, const std::vector<Eigen::Isometry3d>& want) {
    ASSERT_EQ(got.size(), want.size());
    for (size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i].matrix(), want[i].matrix()) << "pose " << i;
  };
  write_kitti_poses(tmp / "p.txt", poses);
  expect_same(read_kitti_poses(tmp / "p.txt"), poses);
  std::vector<Eigen::Isometry3d> odd(3, Eigen::Isometry3d::Identity());
  std::mt19937_64 r(9);
  for (auto& p : odd)
    for (int k = 0; k < 12; ++k) p(k / 4, k % 4) = std::ldexp(double(r()), -60) - 7.0;  // all 53 bits used
  odd[1](1, 0) = 1e-300;
  odd[2](2, 3) = -123456789.123456789;
  write_kitti_poses(tmp / "odd.txt", odd);
  expect_same(read_kitti_poses(tmp / "odd.txt"), odd);  // bit exact
}

TEST(KittiIo, JpegReadsApproximatelyAndRefusesTruncatedFiles) {
  ScratchDir tmp;
  const ImageRGB a = read_png_rgb(raw_image(1));
  write_jpeg_rgb(tmp / "a.jpg", a, 95);
  const ImageRGB b = read_image_rgb(tmp / "a.jpg");
  ASSERT_EQ(b.width, a.width);
  ASSERT_EQ(b.height, a.height);
  double err = 0;
  for (size_t i = 0; i < a.rgb.size(); ++i) err += std::abs(int(a.rgb[i]) - int(b.rgb[i]));
  EXPECT_LT(err / double(a.rgb.size()), 8.0);  // 6.2 measured: 4:2:0 chroma on KITTI's colour noise
  ImageRGB flat;  // a flat colour survives, in RGB order
  flat.width = flat.height = 16;
  for (int i = 0; i < 256; ++i) flat.rgb.insert(flat.rgb.end(), {200, 30, 90});
  write_jpeg_rgb(tmp / "flat.jpg", flat, 95);
  const ImageRGB f = read_jpeg_rgb(tmp / "flat.jpg");
  EXPECT_NEAR(f.rgb[0], 200, 2);
  EXPECT_NEAR(f.rgb[1], 30, 2);
  EXPECT_NEAR(f.rgb[2], 90, 2);
  const std::vector<uint8_t> bytes = read_bytes(tmp / "a.jpg");
  write_bytes(tmp / "cut.jpg", std::vector<uint8_t>(bytes.begin(), bytes.begin() + long(bytes.size() / 2)));
  expect_error([&] { read_image_rgb(tmp / "cut.jpg"); }, {(tmp / "cut.jpg").string(), "truncated"});
  write_text(tmp / "fake.jpg", "not a jpeg");
  expect_error([&] { read_image_rgb(tmp / "fake.jpg"); }, {(tmp / "fake.jpg").string(), "not a JPEG"});
  expect_error([&] { read_image_rgb(tmp / "x.bmp"); }, {"x.bmp", "unsupported image format"});
}

TEST(KittiIo, MissingFilesNameTheFile) {
  const fs::path missing = "/nonexistent/epc/none.png";
  expect_error([&] { read_png_rgb(missing); }, {missing.string(), "not found"});
  expect_error([&] { read_kitti_scalar_png(missing); }, {missing.string(), "not found"});
  expect_error([&] { read_kitti_flow_png(missing); }, {missing.string(), "not found"});
  expect_error([&] { read_obj_map_png(missing); }, {missing.string(), "not found"});
  expect_error([&] { read_kitti_poses("/nonexistent/poses.txt"); }, {"/nonexistent/poses.txt", "not found"});
  expect_error([&] { read_png_rgb(raw_drive()); }, {raw_drive().string(), "directory"});
  ScratchDir tmp;
  expect_error([&] { write_png_rgb(tmp / "no" / "such" / "dir.png", pattern_image(4, 4, 0)); },
               {(tmp / "no" / "such" / "dir.png").string(), "cannot open"});
}

TEST(KittiIo, WrongBitDepthOrChannelsNameTheFileAndLayout) {
  const fs::path rgb = raw_image(0);
  const fs::path disp = kitti2015_root() / "disp_occ_0" / "000001_10.png";
  const fs::path obj = kitti2015_root() / "obj_map" / "000001_10.png";
  expect_error([&] { read_kitti_scalar_png(rgb); }, {rgb.string(), "8-bit RGB", "16-bit grey"});
  expect_error([&] { read_kitti_scalar_png(obj); }, {obj.string(), "8-bit grey"});
  expect_error([&] { read_kitti_flow_png(disp); }, {disp.string(), "16-bit grey", "16-bit RGB"});
  expect_error([&] { read_png_rgb(disp); }, {disp.string(), "16-bit", "8-bit image was expected"});
  expect_error([&] { read_obj_map_png(rgb); }, {rgb.string(), "8-bit RGB"});
  // Grey and RGBA 8-bit PNGs are converted to RGB.
  ScratchDir tmp;
  const uint8_t grey[4] = {0, 100, 200, 255};
  png_encode(tmp / "g.png", 2, 2, 1, 8, grey, nullptr);
  EXPECT_EQ(read_png_rgb(tmp / "g.png").rgb, (std::vector<uint8_t>{0, 0, 0, 100, 100, 100, 200, 200, 200, 255, 255, 255}));
  const uint8_t rgba[8] = {1, 2, 3, 9, 4, 5, 6, 9};
  png_encode(tmp / "a.png", 2, 1, 4, 8, rgba, nullptr);
  EXPECT_EQ(read_png_rgb(tmp / "a.png").rgb, (std::vector<uint8_t>{1, 2, 3, 4, 5, 6}));
}

TEST(KittiIo, TruncatedAndCorruptPngsNameTheFile) {
  ScratchDir tmp;
  const std::vector<uint8_t> bytes = read_bytes(kitti2015_root() / "disp_occ_0" / "000003_10.png");
  ASSERT_GT(bytes.size(), 1000u);
  for (const size_t keep : {bytes.size() / 2, bytes.size() - 13, size_t(40)}) {
    const fs::path cut = tmp / ("cut" + std::to_string(keep) + ".png");
    write_bytes(cut, std::vector<uint8_t>(bytes.begin(), bytes.begin() + long(keep)));
    expect_error([&] { read_kitti_scalar_png(cut); }, {cut.string(), "truncated"});
  }
  const fs::path empty = tmp / "empty.png";
  write_bytes(empty, {});
  expect_error([&] { read_png_rgb(empty); }, {empty.string(), "empty"});
  const fs::path text = tmp / "text.png";
  write_text(text, "this is not a png file at all");
  expect_error([&] { read_png_rgb(text); }, {text.string(), "not a PNG"});
  // A flipped byte inside the compressed data: CRC (or zlib) error, not garbage pixels.
  std::vector<uint8_t> bad = bytes;
  bad[bad.size() / 2] ^= 0x5a;
  const fs::path corrupt = tmp / "corrupt.png";
  write_bytes(corrupt, bad);
  expect_error([&] { read_kitti_scalar_png(corrupt); }, {corrupt.string(), "corrupt"});
}

TEST(KittiIo, WritersRejectValuesTheFormatCannotHold) {
  ScratchDir tmp;
  ScalarMap m;
  m.width = 2;
  m.height = 1;
  m.values = {1.0f, 300.0f};
  expect_error([&] { write_kitti_scalar_png(tmp / "big.png", m); }, {(tmp / "big.png").string(), "exceeds"});
  m.values = {std::nanf(""), 1.0f};
  expect_error([&] { write_kitti_scalar_png(tmp / "nan.png", m); }, {"nan.png", "non-finite"});
  m.values = {1.0f};
  expect_error([&] { write_kitti_scalar_png(tmp / "short.png", m); }, {"short.png", "holds 1 values"});
  std::vector<Eigen::Isometry3d> poses(1, Eigen::Isometry3d::Identity());
  poses[0](0, 3) = INFINITY;
  expect_error([&] { write_kitti_poses(tmp / "p.txt", poses); }, {"p.txt", "non-finite"});
}

TEST(KittiIo, MalformedPoseLinesNameFileAndLine) {
  ScratchDir tmp;
  const std::string ok = "1 0 0 0 0 1 0 0 0 0 1 0\n";
  write_text(tmp / "short.txt", ok + ok + "1 0 0 0 0 1 0 0 0 0 1\n");
  expect_error([&] { read_kitti_poses(tmp / "short.txt"); }, {(tmp / "short.txt").string() + ":3", "11 numbers"});
  write_text(tmp / "word.txt", ok + "1 0 0 0 0 1 0 x 0 0 1 0\n");
  expect_error([&] { read_kitti_poses(tmp / "word.txt"); }, {(tmp / "word.txt").string() + ":2", "'x'"});
  write_text(tmp / "gap.txt", ok + "\n" + ok);
  expect_error([&] { read_kitti_poses(tmp / "gap.txt"); }, {(tmp / "gap.txt").string() + ":2", "empty line"});
  write_text(tmp / "trailing.txt", ok + ok + "\n\n");
  EXPECT_EQ(read_kitti_poses(tmp / "trailing.txt").size(), 2u);
}

}  // namespace
}  // namespace epc::data::test
