// The summary PNG (train/summary.hpp): a caption on every panel, the obj_map row where the
// data has one (epc-synth --raw-motion-gt), the 4-row grid where it has none.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "data/bitmap_font.hpp"
#include "data/colormaps.hpp"
#include "data/datasets.hpp"
#include "data/image_ops.hpp"
#include "data/kitti_io.hpp"
#include "engine/error.hpp"
#include "nets/model.hpp"
#include "tests/support/test_env.hpp"
#include "tests/train/train_fixtures.hpp"
#include "train/summary.hpp"
#include "train/validation.hpp"

namespace epc::train {
namespace {

namespace fs = std::filesystem;
using data::RGB8;
using namespace test_fixtures;

// The captions in grid order (column, row), as train/summary.hpp lists them.
struct Caption {
  int col, row;
  const char* text;
};
const std::vector<Caption> kCaptions = {{0, 0, "input I_t"},    {1, 0, "depth D_t"},
                                        {0, 1, "edges E_t"},    {1, 1, "flow F t->t+1"},
                                        {0, 2, "visibility V"}, {1, 2, "mask S"},
                                        {0, 3, "3-D motion V S M_d"}, {1, 3, "rigid photometric error"}};
const Caption kObjMapCaption{1, 4, "obj_map (ground truth)"};

RGB8 at(const data::ImageRGB& im, int x, int y) {
  const uint8_t* p = &im.rgb[(size_t(y) * size_t(im.width) + size_t(x)) * 3];
  return {p[0], p[1], p[2]};
}

// The caption strip of a panel, clipped at the panel: [0, width) x [0, height) in its corner.
data::TextBox strip_of(const char* text, int w, int h) {
  const int s = summary_caption_scale(w);
  const data::TextBox t = data::text_size(text, s);
  return {std::min(w, t.width + 4 * s), std::min(h, t.height + 4 * s)};
}

// In the strip: some white text, and everything else darkened (<= 35 % of 255, rounded).
void expect_caption(const data::ImageRGB& png, int w, int h, const Caption& c) {
  SCOPED_TRACE(c.text);
  const data::TextBox strip = strip_of(c.text, w, h);
  int white = 0;
  for (int y = 0; y < strip.height; ++y)
    for (int x = 0; x < strip.width; ++x) {
      const RGB8 p = at(png, c.col * w + x, c.row * h + y);
      if (p == RGB8{255, 255, 255})
        ++white;
      else
        ASSERT_LE(std::max({p[0], p[1], p[2]}), 90) << "not darkened at " << x << "," << y;
    }
  EXPECT_GT(white, 20);
}

// A smooth mid-range image, so that neither white text nor the darkening can be mistaken for it.
data::PlanarImage frame(int w, int h, float shift) {
  data::PlanarImage p;
  p.width = w;
  p.height = h;
  p.data.resize(size_t(3) * size_t(w) * size_t(h));
  for (int c = 0; c < 3; ++c)
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        p.data[(size_t(c) * size_t(h) + size_t(y)) * size_t(w) + size_t(x)] =
            0.3f + 0.4f * float((x + 3 * y + 17 * c) % 64) / 64.0f + shift;
  return p;
}

TEST(Summary, EveryPanelIsCaptionedAndTheObjMapAddsARow) {
  const TrainConfig c = micro_config();
  const int w = int(c.model.width), h = int(c.model.height);
  nets::Model model(test::ctx(), c.model);
  model.init(5);
  const data::PlanarImage prev = frame(w, h, -0.02f), target = frame(w, h, 0.0f), next = frame(w, h, 0.02f);
  const std::array<float, 4> K{0.6f * float(w), 1.9f * float(h), 0.5f * float(w), 0.5f * float(h)};
  const fs::path dir = temp_dir("summary");

  SummaryWriter plain(test::ctx(), model, prev, target, next, K);
  plain.write(dir / "plain.png");
  const data::ImageRGB a = data::read_png_rgb(dir / "plain.png");
  ASSERT_EQ(a.width, 2 * w);
  ASSERT_EQ(a.height, 4 * h);
  for (const Caption& cap : kCaptions) expect_caption(a, w, h, cap);
  // Outside its strip the input panel is the input, exactly.
  const data::ImageRGB input = data::to_rgb8(target);
  const data::TextBox strip = strip_of("input I_t", w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (x >= strip.width || y >= strip.height) {
        ASSERT_EQ(at(a, x, y), at(input, x, y)) << x << "," << y;
      }

  // An obj_map at half the size: one object (id 3) on [16, 24) x [8, 14), i.e. [32, 48) x [16, 28) at w x h.
  data::LabelMap obj{w / 2, h / 2, std::vector<uint16_t>(size_t(w / 2) * size_t(h / 2), 0)};
  for (int y = 8; y < 14; ++y)
    for (int x = 16; x < 24; ++x) obj.labels[size_t(y) * size_t(w / 2) + size_t(x)] = 3;
  SummaryWriter with_obj(test::ctx(), model, prev, target, next, K, obj);
  with_obj.write(dir / "obj_map.png");
  const data::ImageRGB b = data::read_png_rgb(dir / "obj_map.png");
  ASSERT_EQ(b.width, 2 * w);
  ASSERT_EQ(b.height, 5 * h);
  // The first 4 rows as without it.
  EXPECT_TRUE(std::equal(a.rgb.begin(), a.rgb.end(), b.rgb.begin()));
  expect_caption(b, w, h, kObjMapCaption);
  const data::TextBox obj_strip = strip_of(kObjMapCaption.text, w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      ASSERT_EQ(at(b, x, 4 * h + y), (RGB8{0, 0, 0})) << "the left panel of the obj_map row is black";
      if (x < obj_strip.width && y < obj_strip.height) continue;
      const bool moving = x >= 32 && x < 48 && y >= 16 && y < 28;
      ASSERT_EQ(at(b, w + x, 4 * h + y), data::magma(moving ? 1.0f : 0.0f)) << x << "," << y;
    }
}

// A synthetic set with the motion ground truth at the tiny config's 256x128 (3 drives, the
// micro config holds out the third), made once per process.
const fs::path& synthetic_data_with_motion_gt() {
  static const fs::path dir = [] {
    const fs::path d = temp_dir("data_motion_gt");
    const std::string cmd = std::string(EPC_SYNTH_EXE) + " --out " + d.string() +
                            " --width 256 --height 128 --sequences 3 --frames 4 --kitti2015-pairs 0 --ss 1"
                            " --raw-motion-gt > /dev/null";
    if (std::system(cmd.c_str()) != 0) throw Error("epc-synth failed: " + cmd);
    return d;
  }();
  return dir;
}

TEST(Summary, ValidatorShowsTheObjMapOfSyntheticDataWithMotionGroundTruth) {
  TrainConfig c = micro_config();
  c.model.width = 256;
  c.model.height = 128;
  c.schedule.summary_png = true;
  const int w = 256, h = 128;
  const fs::path root = synthetic_data_with_motion_gt();
  nets::Model model(test::ctx(), c.model);
  model.init(5);
  Validator v(test::ctx(), model, c, open_train_data(c, root));
  const fs::path png = temp_dir("summary_obj_map") / "summary.png";
  v.write_summary(png);
  const data::ImageRGB s = data::read_png_rgb(png);
  ASSERT_EQ(s.width, 2 * w);
  ASSERT_EQ(s.height, 5 * h);
  for (const Caption& cap : kCaptions) expect_caption(s, w, h, cap);
  expect_caption(s, w, h, kObjMapCaption);
  // The summary's frame is the middle sample of the held-out drive (train/validation.cpp).
  data::KittiRawOptions o;
  o.root = root;
  o.drives = c.data.val_drives;
  o.stereo = false;
  const data::KittiRawDataset triples(o);
  const auto& item = triples.item(triples.size() / 2);
  char name[32];
  std::snprintf(name, sizeof name, "%010lld.png", item.frame);
  const data::LabelMap obj = data::read_obj_map_png(root / item.drive / "synth_gt" / "obj_map" / name);
  ASSERT_EQ(obj.width, w);
  const data::TextBox strip = strip_of(kObjMapCaption.text, w, h);
  for (int y = strip.height; y < h; ++y)
    for (int x = 0; x < w; ++x)
      ASSERT_EQ(at(s, w + x, 4 * h + y), data::magma(obj.labels[size_t(y) * size_t(w) + size_t(x)] > 0 ? 1.0f : 0.0f))
          << x << "," << y;
}

TEST(Summary, ValidatorKeepsFourRowsWithoutAnObjMap) {
  TrainConfig c = micro_config();  // its synthetic set has no --raw-motion-gt
  c.schedule.summary_png = true;
  nets::Model model(test::ctx(), c.model);
  model.init(5);
  Validator v(test::ctx(), model, c, open_train_data(c, synthetic_data()));
  const fs::path png = temp_dir("summary_plain") / "summary.png";
  v.write_summary(png);
  EXPECT_EQ(data::read_png_size(png), (std::array<int, 2>{2 * int(c.model.width), 4 * int(c.model.height)}));
}

}  // namespace
}  // namespace epc::train
