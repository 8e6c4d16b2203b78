// Batching: shapes and intrinsics after resizing, flip with stereo swap, colour jitter,
// seeded and resumable order, background threads giving the same batches, bad samples, and the
// data-parallel shards of a global batch.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <set>

#include "data/loader.hpp"
#include "tests/data/data_test_util.hpp"

namespace epc::data::test {
namespace {

std::shared_ptr<const Dataset> real_raw() {
  KittiRawOptions o;
  o.root = raw_root();
  return std::make_shared<KittiRawDataset>(o);
}

// A synthetic raw tree: `frames` frames of 96x40 (S_rect matches), triplets t = 1..frames-2.
struct SmallRaw {
  ScratchDir dir;
  fs::path drive;
  std::shared_ptr<const KittiRawDataset> ds;
  explicit SmallRaw(int frames, bool stereo = true) {
    drive = make_raw_tree(dir.path(), frames, 96, 40);
    KittiRawOptions o;
    o.root = dir.path();
    o.stereo = stereo;
    ds = std::make_shared<KittiRawDataset>(o);
  }
};

std::vector<float> plane_of(const std::vector<float>& batch, int i, size_t plane) {
  return std::vector<float>(batch.begin() + long(size_t(i) * plane), batch.begin() + long(size_t(i + 1) * plane));
}

std::vector<float> expected(const ImageRGB& img, int w, int h, bool flip) {
  PlanarImage p = resize_to_planar(img, w, h);
  if (flip) flip_horizontal(p);
  return p.data;
}

TEST(Loader, RealTripletsWithStereoAndScaledIntrinsics) {
  auto ds = real_raw();
  LoaderOptions o;
  o.batch_size = 2;
  o.width = 416;
  o.height = 128;
  o.shuffle = false;
  o.stereo = true;
  Loader loader(ds, o);
  Batch b;
  ASSERT_TRUE(loader.next(b));
  EXPECT_EQ(b.n, 2);
  EXPECT_EQ(b.width, 416);
  EXPECT_EQ(b.height, 128);
  const size_t plane = size_t(3) * 416 * 128;
  EXPECT_EQ(b.target.size(), 2 * plane);
  ASSERT_EQ(b.sources.size(), 2u);
  EXPECT_EQ(b.sources[1].size(), 2 * plane);
  EXPECT_EQ(b.stereo.size(), 2 * plane);
  EXPECT_EQ(b.intrinsics.size(), 8u);
  EXPECT_EQ(b.ids[0], "2011_09_26/2011_09_26_drive_0023_sync 1 l");
  EXPECT_EQ(b.indices, (std::vector<size_t>{0, 1}));
  for (float v : b.target) ASSERT_TRUE(v >= 0.0f && v <= 1.0f);
  // fx * sx, cx' = (cx + 0.5) * sx - 0.5 (pixel centres at integers).
  const double sx = 416.0 / 1242.0, sy = 128.0 / 375.0;
  EXPECT_FLOAT_EQ(b.intrinsics[0], float(721.5377 * sx));
  EXPECT_FLOAT_EQ(b.intrinsics[1], float(721.5377 * sy));
  EXPECT_FLOAT_EQ(b.intrinsics[2], float((609.5593 + 0.5) * sx - 0.5));
  EXPECT_FLOAT_EQ(b.intrinsics[3], float((172.854 + 0.5) * sy - 0.5));
  EXPECT_NEAR(b.stereo_tx[0], 0.5327, 0.0005);  // the stereo image is the right camera's
  // The tensors are the resized images: target t, sources t-1 and t+1, stereo = right of t.
  EXPECT_EQ(plane_of(b.target, 1, plane), expected(read_png_rgb(raw_image(2)), 416, 128, false));
  EXPECT_EQ(plane_of(b.sources[0], 1, plane), expected(read_png_rgb(raw_image(1)), 416, 128, false));
  EXPECT_EQ(plane_of(b.sources[1], 1, plane), expected(read_png_rgb(raw_image(3)), 416, 128, false));
  EXPECT_EQ(plane_of(b.stereo, 1, plane), expected(read_png_rgb(raw_image(2, true)), 416, 128, false));
  EXPECT_EQ(loader.state(), (LoaderState{0, 2}));
}

TEST(Loader, FlipSwapsStereoAndMirrorsCx) {
  SmallRaw raw(5);
  LoaderOptions o;
  o.batch_size = 3;
  o.width = 48;
  o.height = 20;
  o.shuffle = false;
  o.stereo = true;
  o.augment = true;
  o.augmentation.flip_probability = 1.0;
  o.augmentation.color_probability = 0.0;
  Loader flipped(raw.ds, o);
  o.augment = false;
  Loader plain(raw.ds, o);
  Batch f, p;
  ASSERT_TRUE(flipped.next(f));
  ASSERT_TRUE(plain.next(p));
  const size_t plane = size_t(3) * 48 * 20;
  auto img = [&](int frame, bool right) {
    char name[32];
    std::snprintf(name, sizeof name, "%010d.png", frame);
    return read_png_rgb(raw.drive / (right ? "image_03" : "image_02") / "data" / name);
  };
  for (int i = 0; i < 3; ++i) {
    const int t = i + 1;
    EXPECT_EQ(f.flipped[size_t(i)], 1);
    EXPECT_EQ(p.flipped[size_t(i)], 0);
    // The mirrored right image is the new left (target); the mirrored left is its stereo
    // partner; the sources are the mirrored right camera's t-1 and t+1.
    EXPECT_EQ(plane_of(f.target, i, plane), expected(img(t, true), 48, 20, true));
    EXPECT_EQ(plane_of(f.stereo, i, plane), expected(img(t, false), 48, 20, true));
    EXPECT_EQ(plane_of(f.sources[0], i, plane), expected(img(t - 1, true), 48, 20, true));
    EXPECT_EQ(plane_of(f.sources[1], i, plane), expected(img(t + 1, true), 48, 20, true));
    EXPECT_EQ(plane_of(p.target, i, plane), expected(img(t, false), 48, 20, false));
    // cx -> W - 1 - cx; fx, fy, cy unchanged; the stereo camera is still on the right.
    EXPECT_FLOAT_EQ(f.intrinsics[size_t(4 * i + 2)], 47.0f - p.intrinsics[size_t(4 * i + 2)]);
    EXPECT_FLOAT_EQ(f.intrinsics[size_t(4 * i + 0)], p.intrinsics[size_t(4 * i + 0)]);
    EXPECT_FLOAT_EQ(f.intrinsics[size_t(4 * i + 3)], p.intrinsics[size_t(4 * i + 3)]);
    EXPECT_GT(f.stereo_tx[size_t(i)], 0.5f);
    EXPECT_FLOAT_EQ(f.stereo_tx[size_t(i)], p.stereo_tx[size_t(i)]);
  }
  // Without stereo batches a flip only mirrors (no swap).
  o.stereo = false;
  o.augment = true;
  Loader mono(raw.ds, o);
  Batch m;
  ASSERT_TRUE(mono.next(m));
  EXPECT_TRUE(m.stereo.empty());
  EXPECT_EQ(plane_of(m.target, 0, plane), expected(img(1, false), 48, 20, true));
  EXPECT_EQ(plane_of(m.sources[1], 0, plane), expected(img(2, false), 48, 20, true));
}

TEST(Loader, ColorJitterIsSharedByTheImagesOfASample) {
  SmallRaw raw(6);
  LoaderOptions o;
  o.batch_size = 4;
  o.width = 96;
  o.height = 40;
  o.shuffle = false;
  o.stereo = true;
  o.augment = true;
  o.keep_unjittered = true;
  o.augmentation.flip_probability = 0.0;
  o.augmentation.color_probability = 1.0;
  o.augmentation.contrast = 0.0;
  o.augmentation.saturation = 0.0;
  o.augmentation.hue = 0.0;  // brightness only: every image of a sample scaled by the same factor
  Loader loader(raw.ds, o);
  Batch b;
  ASSERT_TRUE(loader.next(b));
  const size_t plane = size_t(3) * 96 * 40;
  o.augment = false;
  o.keep_unjittered = false;
  Loader plain(raw.ds, o);
  Batch p;
  ASSERT_TRUE(plain.next(p));
  EXPECT_EQ(b.target_plain, p.target);
  EXPECT_EQ(b.sources_plain[0], p.sources[0]);
  EXPECT_EQ(b.stereo_plain, p.stereo);
  std::set<float> factors;
  for (int i = 0; i < 4; ++i) {
    double ratio = 0;
    int n = 0;
    for (const auto* pair : {&b.target, &b.sources[0], &b.sources[1], &b.stereo}) {
      const auto& jit = *pair;
      const auto& ref = pair == &b.target ? b.target_plain
                        : pair == &b.stereo ? b.stereo_plain
                        : pair == &b.sources[0] ? b.sources_plain[0] : b.sources_plain[1];
      double r = 0;
      int m = 0;
      for (size_t k = size_t(i) * plane; k < size_t(i + 1) * plane; ++k)
        if (ref[k] > 0.05f && jit[k] < 0.99f && ref[k] < 0.8f) r += jit[k] / ref[k], ++m;
      ASSERT_GT(m, 100);
      r /= m;
      if (n) {
        EXPECT_NEAR(r, ratio / n, 1e-4) << "sample " << i;
      }
      ratio += r;
      ++n;
    }
    const double f = ratio / n;
    EXPECT_GE(f, 0.8 - 1e-4);
    EXPECT_LE(f, 1.2 + 1e-4);
    factors.insert(float(f));
  }
  EXPECT_EQ(factors.size(), 4u);  // a different draw for every sample
}

TEST(Loader, SeededShuffleIsDeterministicAndThreadIndependent) {
  SmallRaw raw(14);  // 12 samples
  LoaderOptions o;
  o.batch_size = 4;
  o.width = 32;
  o.height = 16;
  o.seed = 1234;
  o.stereo = true;
  o.augment = true;
  o.epochs = 2;
  auto run = [&](int threads, uint64_t seed) {
    LoaderOptions p = o;
    p.threads = threads;
    p.seed = seed;
    Loader l(raw.ds, p);
    std::vector<Batch> out;
    Batch b;
    while (l.next(b)) out.push_back(b);
    return out;
  };
  const auto a = run(2, 1234), s = run(0, 1234), c = run(3, 1234), d = run(2, 99);
  ASSERT_EQ(a.size(), 6u);  // 2 epochs of 12 / 4
  ASSERT_EQ(s.size(), 6u);
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].indices, s[k].indices);
    EXPECT_EQ(a[k].target, s[k].target);  // bitwise, whatever the thread count
    EXPECT_EQ(a[k].stereo, s[k].stereo);
    EXPECT_EQ(a[k].intrinsics, s[k].intrinsics);
    EXPECT_EQ(a[k].flipped, c[k].flipped);
    EXPECT_EQ(a[k].sources[1], c[k].sources[1]);
  }
  // Each epoch is a permutation; the two epochs differ; another seed gives another order.
  for (int e = 0; e < 2; ++e) {
    std::set<size_t> seen;
    for (int k = 0; k < 3; ++k)
      for (size_t i : a[size_t(3 * e + k)].indices) seen.insert(i);
    EXPECT_EQ(seen.size(), 12u);
    EXPECT_EQ(a[size_t(3 * e)].epoch, uint64_t(e));
  }
  std::vector<size_t> e0, e1, other;
  for (int k = 0; k < 3; ++k) {
    e0.insert(e0.end(), a[size_t(k)].indices.begin(), a[size_t(k)].indices.end());
    e1.insert(e1.end(), a[size_t(k + 3)].indices.begin(), a[size_t(k + 3)].indices.end());
    other.insert(other.end(), d[size_t(k)].indices.begin(), d[size_t(k)].indices.end());
  }
  EXPECT_NE(e0, e1);
  EXPECT_NE(e0, other);
  Loader l(raw.ds, o);
  EXPECT_EQ(l.epoch_order(0), e0);
  EXPECT_EQ(l.epoch_order(1), e1);
  size_t flips = 0;
  for (const Batch& b : a)
    for (uint8_t f : b.flipped) flips += f;
  EXPECT_GT(flips, 3u);  // p = 0.5 over 24 samples
  EXPECT_LT(flips, 21u);
}

TEST(Loader, ResumesFromASavedState) {
  SmallRaw raw(12);  // 10 samples
  LoaderOptions o;
  o.batch_size = 3;  // 3 full batches per epoch, the 10th sample dropped
  o.width = 24;
  o.height = 10;
  o.seed = 7;
  o.augment = true;
  o.stereo = true;
  Loader full(raw.ds, o);
  std::vector<Batch> ref;
  std::vector<LoaderState> states;
  Batch b;
  for (int k = 0; k < 8; ++k) {
    ASSERT_TRUE(full.next(b));
    ref.push_back(b);
    states.push_back(full.state());
  }
  EXPECT_EQ(states[0], (LoaderState{0, 3}));
  EXPECT_EQ(states[2], (LoaderState{0, 9}));  // the 10th of epoch 0 is still to come (and dropped)
  EXPECT_EQ(ref[3].epoch, 1u);
  EXPECT_EQ(states[3], (LoaderState{1, 3}));
  for (int k : {0, 2, 4}) {  // resume after batch k: mid-epoch, before a drop, after a boundary
    Loader resumed(raw.ds, o, states[size_t(k)]);
    for (int j = k + 1; j < 8; ++j) {
      ASSERT_TRUE(resumed.next(b));
      EXPECT_EQ(b.indices, ref[size_t(j)].indices) << "resumed after " << k << ", batch " << j;
      EXPECT_EQ(b.target, ref[size_t(j)].target);
      EXPECT_EQ(b.flipped, ref[size_t(j)].flipped);
      EXPECT_EQ(resumed.state(), states[size_t(j)]);
    }
  }
  expect_error([&] { Loader bad(raw.ds, o, LoaderState{0, 10}); }, {"start position 10"});
}

// Shards of global batches (data-parallel ranks, micro-batches): together they serve exactly the
// batches of one loader with the global batch, samples and augmentation alike, whatever the
// split; their states agree and resume.
TEST(Loader, ShardsTogetherServeTheGlobalBatch) {
  SmallRaw raw(16);  // 14 samples: two global batches of 6 per epoch, 2 dropped
  LoaderOptions o;
  o.width = 24;
  o.height = 10;
  o.seed = 11;
  o.augment = true;
  o.stereo = true;
  o.keep_unjittered = true;
  o.epochs = 2;
  o.batch_size = 6;
  std::vector<Batch> global;
  {
    Loader l(raw.ds, o);
    Batch b;
    while (l.next(b)) global.push_back(b);
  }
  ASSERT_EQ(global.size(), 4u);
  // 3 ranks x batch 2; 1 rank x batch 2 x 3 micro-batches; ranks of 1 and 2 micro-batches.
  for (std::vector<std::pair<int, int>> split : {std::vector<std::pair<int, int>>{{0, 1}, {1, 2}, {2, 3}},
                                                 std::vector<std::pair<int, int>>{{0, 3}},
                                                 std::vector<std::pair<int, int>>{{0, 1}, {1, 3}}}) {
    std::vector<std::vector<Batch>> served(split.size());
    std::vector<std::vector<LoaderState>> states(split.size());
    for (size_t r = 0; r < split.size(); ++r) {
      LoaderOptions p = o;
      p.batch_size = 2;
      p.shards = 3;
      p.shard_begin = split[r].first;
      p.shard_end = split[r].second;
      p.threads = int(r % 2) * 2;  // with and without threads
      Loader l(raw.ds, p);
      Batch b;
      while (l.next(b)) {
        served[r].push_back(b);
        states[r].push_back(l.state());
      }
    }
    for (size_t q = 0; q < global.size(); ++q) {
      std::vector<size_t> indices;
      std::vector<float> target, stereo_plain;
      std::vector<uint8_t> flipped;
      for (size_t r = 0; r < split.size(); ++r) {
        const int per = split[r].second - split[r].first;
        ASSERT_EQ(served[r].size(), global.size() * size_t(per));
        for (int k = 0; k < per; ++k) {
          const Batch& b = served[r][q * size_t(per) + size_t(k)];
          EXPECT_EQ(b.epoch, global[q].epoch);
          indices.insert(indices.end(), b.indices.begin(), b.indices.end());
          target.insert(target.end(), b.target.begin(), b.target.end());
          stereo_plain.insert(stereo_plain.end(), b.stereo_plain.begin(), b.stereo_plain.end());
          flipped.insert(flipped.end(), b.flipped.begin(), b.flipped.end());
        }
        // Every shard's state after its last batch of a global batch is the same.
        EXPECT_EQ(states[r][(q + 1) * size_t(per) - 1], states[0][(q + 1) * size_t(split[0].second - split[0].first) - 1]);
      }
      EXPECT_EQ(indices, global[q].indices) << "global batch " << q;
      EXPECT_EQ(target, global[q].target);
      EXPECT_EQ(stereo_plain, global[q].stereo_plain);
      EXPECT_EQ(flipped, global[q].flipped);
    }
  }
  // Resume a shard from the state after global batch 1 (an epoch boundary: 2 samples dropped).
  LoaderOptions p = o;
  p.batch_size = 2;
  p.shards = 3;
  p.shard_begin = 1;
  p.shard_end = 2;
  LoaderState after;
  std::vector<Batch> rest;
  {
    Loader l(raw.ds, p);
    Batch b;
    ASSERT_TRUE(l.next(b));
    ASSERT_TRUE(l.next(b));
    after = l.state();
    while (l.next(b)) rest.push_back(b);
  }
  EXPECT_EQ(after, (LoaderState{1, 0}));
  Loader resumed(raw.ds, p, after);
  Batch b;
  for (const Batch& want : rest) {
    ASSERT_TRUE(resumed.next(b));
    EXPECT_EQ(b.indices, want.indices);
    EXPECT_EQ(b.target, want.target);
  }
  EXPECT_FALSE(resumed.next(b));
  expect_error([&] { Loader bad(raw.ds, p, LoaderState{0, 2}); }, {"start position 2", "global batch of 6"});
  p.skip_bad = true;
  expect_error([&] { Loader bad(raw.ds, p); }, {"sharded", "skip_bad"});
  p.skip_bad = false;
  p.shards = 8;
  p.shard_end = 2;
  expect_error([&] { Loader bad(raw.ds, p); }, {"global batch of 16", "epoch of 14"});
  p.shard_end = 9;
  expect_error([&] { Loader bad(raw.ds, p); }, {"not a range of shards"});
}

TEST(Loader, EpochEndsWithOrWithoutTheShortBatch) {
  SmallRaw raw(9);  // 7 samples
  LoaderOptions o;
  o.batch_size = 3;
  o.width = 16;
  o.height = 8;
  o.shuffle = false;
  o.epochs = 1;
  o.threads = 1;
  Loader drop(raw.ds, o);
  Batch b;
  int n = 0;
  while (drop.next(b)) ++n;
  EXPECT_EQ(n, 2);
  EXPECT_FALSE(drop.next(b));
  o.drop_last = false;
  Loader keep(raw.ds, o);
  std::vector<int> sizes;
  while (keep.next(b)) sizes.push_back(b.n);
  EXPECT_EQ(sizes, (std::vector<int>{3, 3, 1}));
  EXPECT_EQ(b.target.size(), size_t(3) * 16 * 8);  // the short batch is sized to its n
  EXPECT_EQ(keep.stats().samples, 7u);
}

#ifdef __linux__
// The nice values of this process's threads (field 19 of /proc/self/task/<tid>/stat).
std::vector<int> thread_nice_values() {
  std::vector<int> out;
  for (const auto& e : fs::directory_iterator("/proc/self/task")) {
    std::ifstream in(e.path() / "stat");
    std::string stat((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::istringstream fields(stat.substr(stat.rfind(')') + 2));  // after "pid (comm) "
    std::string f;
    for (int i = 3; i <= 19 && fields >> f; ++i)
      if (i == 19) out.push_back(std::stoi(f));
  }
  return out;
}

// Once constructed, the loading threads run at thread_nice (or the process's, if that is
// higher: an unprivileged thread cannot lower it), the others as they were.
TEST(Loader, ThreadsRunAtTheirNiceValue) {
  SmallRaw raw(9);
  LoaderOptions o;
  o.batch_size = 2;
  o.width = 16;
  o.height = 8;
  o.threads = 2;
  const std::vector<int> before = thread_nice_values();
  ASSERT_FALSE(before.empty());
  const int base = *std::max_element(before.begin(), before.end());
  ASSERT_LT(base, 19) << "the tests run at nice 19 already";
  for (int nice : {0, 19}) {
    o.thread_nice = nice;
    Loader l(raw.ds, o);
    const std::vector<int> v = thread_nice_values();
    ASSERT_EQ(v.size(), before.size() + 2);
    EXPECT_EQ(std::count(v.begin(), v.end(), 19), nice == 19 ? 2 : 0) << "nice " << nice;
    Batch b;
    EXPECT_TRUE(l.next(b));
  }
}
#endif

TEST(Loader, BadSamplesAreErrorsOrCountedSkips) {
  SmallRaw raw(7);  // 5 samples, t = 1..5
  const fs::path victim = raw.drive / "image_02" / "data" / "0000000003.png";
  auto bytes = read_bytes(victim);
  bytes.resize(bytes.size() / 3);
  write_bytes(victim, bytes);  // samples t = 2, 3, 4 need it
  LoaderOptions o;
  o.batch_size = 2;
  o.width = 16;
  o.height = 8;
  o.shuffle = false;
  o.epochs = 1;
  {
    Loader strict(raw.ds, o);
    Batch b;
    expect_error([&] { strict.next(b); }, {victim.string(), "truncated"});
    expect_error([&] { strict.next(b); }, {victim.string()});  // stays failed
    EXPECT_EQ(strict.state(), (LoaderState{0, 0}));
  }
  o.skip_bad = true;
  Loader lenient(raw.ds, o);
  Batch b;
  ASSERT_TRUE(lenient.next(b));
  EXPECT_EQ(b.n, 2);
  EXPECT_EQ(b.ids[0], "2011_09_26/2011_09_26_drive_0001_sync 1 l");
  EXPECT_EQ(b.ids[1], "2011_09_26/2011_09_26_drive_0001_sync 5 l");
  EXPECT_FALSE(lenient.next(b));
  EXPECT_EQ(lenient.skipped().count, 3u);
  ASSERT_EQ(lenient.skipped().reasons.size(), 3u);
  EXPECT_NE(lenient.skipped().reasons[0].find(victim.string()), std::string::npos);
  EXPECT_NE(lenient.skipped().reasons[0].find("sync 2 l"), std::string::npos) << lenient.skipped().reasons[0];
}

TEST(Loader, OptionAndDatasetMismatches) {
  ScratchDir tmp;
  for (int i = 0; i < 4; ++i) write_png_rgb(tmp / numbered("f", i, ".png"), pattern_image(20, 10, i));
  ImageFolderOptions fo;
  fo.dir = tmp.path();
  auto folder = std::make_shared<ImageFolderDataset>(fo);
  LoaderOptions o;
  o.batch_size = 2;
  o.width = 10;
  o.height = 5;
  o.threads = 0;
  {
    Loader l(folder, o);
    Batch b;
    expect_error([&] { l.next(b); }, {"sample f", ".png has no intrinsics"});
  }
  o.require_intrinsics = false;
  {
    Loader l(folder, o);
    Batch b;
    ASSERT_TRUE(l.next(b));
    EXPECT_EQ(b.intrinsics, std::vector<float>(8, 0.0f));
  }
  o.stereo = true;
  expect_error([&] { Loader l(folder, o); }, {"image_folder", "no stereo image"});
  o.stereo = false;
  o.sources = 3;
  expect_error([&] { Loader l(folder, o); }, {"3 sources", "has 2"});
  o.sources = 1;  // the first source only (t-1)
  {
    Loader l(folder, o);
    Batch b;
    ASSERT_TRUE(l.next(b));
    EXPECT_EQ(b.sources.size(), 1u);
  }
  o.sources = -1;
  o.batch_size = 0;
  expect_error([&] { Loader l(folder, o); }, {"batch_size"});
  o.batch_size = 1;
  for (int nice : {-1, 20}) {
    o.thread_nice = nice;
    expect_error([&] { Loader l(folder, o); }, {"thread_nice must be in [0, 19], not " + std::to_string(nice)});
  }
  o.thread_nice = 19;
  o.batch_size = 1;
  o.augmentation.hue = 0.7;
  expect_error([&] { Loader l(folder, o); }, {"hue"});
  // Intrinsics given for the folder are scaled like the KITTI ones.
  fo.intrinsics = Intrinsics{30, 30, 9.5, 4.5};
  o.augmentation.hue = 0.1;
  o.shuffle = false;
  Loader l(std::make_shared<ImageFolderDataset>(fo), o);
  Batch b;
  ASSERT_TRUE(l.next(b));
  EXPECT_EQ(b.intrinsics, (std::vector<float>{15.0f, 15.0f, 4.5f, 2.0f}));  // (9.5+0.5)/2-0.5, (4.5+0.5)/2-0.5
}

}  // namespace
}  // namespace epc::data::test
