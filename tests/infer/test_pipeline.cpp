// The inference pipeline on lavapipe with a tiny random checkpoint: every output decodes at
// the original resolution, depth stays in range, poses are well formed, batching replays the
// graphs recorded once and gives the results of one-by-one processing, bad checkpoints fail.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "data/kitti_io.hpp"
#include "data/video/video_dataset.hpp"
#include "engine/checkpoint.hpp"
#include "engine/error.hpp"
#include "infer/graphs.hpp"
#include "infer/pipeline.hpp"
#include "tests/infer/infer_test_util.hpp"

namespace fs = std::filesystem;

namespace epc::infer {
namespace {

using test::TempDir;

constexpr int kW = 150, kH = 70;  // original size: not the network's 128x64, not a multiple of anything
constexpr int kFrames = 5;

class PipelineTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir("pipeline");
    test::make_checkpoint(*dir_ / "tiny.safetensors");
    fs::create_directories(*dir_ / "seq");
    for (int i = 0; i < kFrames; ++i)
      data::write_png_rgb(*dir_ / "seq" / ("img" + std::to_string(i) + ".png"), test::synthetic_frame(kW, kH, i));
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static fs::path checkpoint() { return *dir_ / "tiny.safetensors"; }
  static Inputs folder() {
    InputOptions o;
    o.path = *dir_ / "seq";
    return open_inputs(o);
  }
  static RunSummary run(const fs::path& out, int batch, bool depth_only = false) {
    PipelineOptions po;
    po.out = out;
    po.batch = batch;
    po.depth_only = depth_only;
    po.progress = false;
    po.outputs.ply = true;
    Pipeline p(epc::test::ctx(), checkpoint(), po);
    EXPECT_EQ(p.graphs_recorded(), depth_only ? 1u : 2u);
    return p.run(folder());
  }
  static TempDir* dir_;
};
TempDir* PipelineTest::dir_ = nullptr;

std::vector<std::vector<double>> read_pose_lines(const fs::path& file) {
  std::ifstream in(file);
  std::vector<std::vector<double>> lines;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    std::vector<double> v;
    double x;
    while (ss >> x) v.push_back(x);
    lines.push_back(v);
  }
  return lines;
}

TEST_F(PipelineTest, EveryOutputDecodesAtTheOriginalSize) {
  TempDir out("pipeline_out");
  const RunSummary s = run(out.path(), 2);
  ASSERT_EQ(s.frames.size(), size_t(kFrames));
  EXPECT_EQ(s.depth_replays, 3u);  // 5 frames in batches of 2
  EXPECT_EQ(s.pair_replays, 2u);   // 4 pairs in batches of 2
  const nets::ModelConfig cfg = test::tiny_config();
  for (int i = 0; i < kFrames; ++i) {
    const std::string key = "img" + std::to_string(i);
    SCOPED_TRACE(key);
    const data::ScalarMap depth = data::read_kitti_scalar_png(out / ("depth/" + key + ".png"));
    ASSERT_EQ(depth.width, kW);
    ASSERT_EQ(depth.height, kH);
    for (float d : depth.values) {
      ASSERT_GE(d, cfg.min_depth - 1.0f / 256);
      ASSERT_LE(d, cfg.max_depth + 1.0f / 256);
    }
    const data::ScalarMap disp = data::read_kitti_scalar_png(out / ("disp/" + key + ".png"));
    EXPECT_EQ(disp.width, kW);
    EXPECT_EQ(data::read_png_rgb(out / ("depth_color/" + key + ".png")).width, kW);
    EXPECT_TRUE(fs::is_regular_file(out / ("cloud/" + key + ".ply")));
    const bool pair = i + 1 < kFrames;
    EXPECT_EQ(fs::exists(out / ("flow/" + key + ".png")), pair);
    if (!pair) continue;
    const data::FlowMap flow = data::read_kitti_flow_png(out / ("flow/" + key + ".png"));
    EXPECT_EQ(flow.width, kW);
    EXPECT_EQ(flow.height, kH);
    EXPECT_EQ(data::read_png_rgb(out / ("flow_color/" + key + ".png")).height, kH);
    EXPECT_EQ(data::read_kitti_scalar_png(out / ("disp_next/" + key + ".png")).width, kW);
    const data::LabelMap mask = data::read_obj_map_png(out / ("mask/" + key + ".png"));  // 8-bit grey
    EXPECT_EQ(mask.width, kW);
    EXPECT_EQ(data::read_png_rgb(out / ("motion3d/" + key + ".png")).width, kW);
    EXPECT_EQ(data::read_kitti_scalar_png(out / ("residual/" + key + ".png")).height, kH);
    const data::ScalarMap err = data::read_kitti_scalar_png(out / ("rigid_error/" + key + ".png"));
    EXPECT_EQ(err.width, kW);
    EXPECT_EQ(data::read_kitti_scalar_png(out / ("residual_flow/" + key + ".png")).width, kW);
    EXPECT_EQ(s.frames[size_t(i)].outputs.size(), 12u);
  }
  // poses.txt: one line of 12 numbers per frame, the first the identity.
  const auto poses = read_pose_lines(out / "poses.txt");
  ASSERT_EQ(poses.size(), size_t(kFrames));
  for (const auto& p : poses) ASSERT_EQ(p.size(), 12u);
  const std::vector<double> eye = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0};
  EXPECT_EQ(poses[0], eye);
  EXPECT_NE(poses[1], eye);
  // summary.json names every written file.
  std::ifstream in(out / "summary.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  ASSERT_EQ(j["frames"].size(), size_t(kFrames));
  EXPECT_EQ(j["frames"][0]["key"], "img0");
  for (const auto& f : j["frames"])
    for (const auto& o : f["outputs"]) EXPECT_TRUE(fs::is_regular_file(out / o.get<std::string>())) << o;
  EXPECT_GT(j["ms_per_frame"].get<double>(), 0.0);
  EXPECT_EQ(j["model"]["depth_width"], 0.25);
  EXPECT_EQ(j["graphs_recorded"], 2);
}

// Frames > batch: the graphs recorded once and replayed give what one-by-one processing gives.
TEST_F(PipelineTest, BatchedReplaysMatchOneByOne) {
  TempDir one("pipeline_b1"), three("pipeline_b3");
  const RunSummary a = run(one.path(), 1);
  const RunSummary b = run(three.path(), 3);
  EXPECT_EQ(a.depth_replays, 5u);
  EXPECT_EQ(b.depth_replays, 2u);
  EXPECT_EQ(b.pair_replays, 2u);
  for (int i = 0; i < kFrames; ++i) {
    const std::string key = "img" + std::to_string(i);
    const auto da = data::read_kitti_scalar_png(one / ("depth/" + key + ".png"));
    const auto db = data::read_kitti_scalar_png(three / ("depth/" + key + ".png"));
    for (size_t p = 0; p < da.values.size(); ++p) ASSERT_NEAR(da.values[p], db.values[p], 1.01 / 256) << key;
    if (i + 1 == kFrames) continue;
    const auto fa = data::read_kitti_flow_png(one / ("flow/" + key + ".png"));
    const auto fb = data::read_kitti_flow_png(three / ("flow/" + key + ".png"));
    for (size_t p = 0; p < fa.u.size(); ++p) ASSERT_NEAR(fa.u[p], fb.u[p], 1.01 / 64) << key;
  }
  const auto pa = read_pose_lines(one / "poses.txt"), pb = read_pose_lines(three / "poses.txt");
  ASSERT_EQ(pa.size(), pb.size());
  for (size_t l = 0; l < pa.size(); ++l)
    for (size_t k = 0; k < 12; ++k) EXPECT_NEAR(pa[l][k], pb[l][k], 1e-5);
}

TEST_F(PipelineTest, DepthOnlyRecordsOneGraph) {
  TempDir out("pipeline_depth_only");
  const RunSummary s = run(out.path(), 4, true);
  EXPECT_EQ(s.pair_replays, 0u);
  EXPECT_EQ(s.depth_replays, 2u);
  EXPECT_FALSE(fs::exists(out / "flow"));
  EXPECT_FALSE(fs::exists(out / "poses.txt"));
  EXPECT_TRUE(fs::is_regular_file(out / "depth/img4.png"));
}

TEST_F(PipelineTest, VideoFramesAndASingleImage) {
  if (!data::video_support_available()) GTEST_SKIP() << "no OpenCV video support";
  TempDir dir("pipeline_video");
  std::vector<data::ImageRGB> frames;
  for (int i = 0; i < 3; ++i) frames.push_back(test::synthetic_frame(160, 64, i));
  data::write_video(dir / "clip.avi", frames, 10.0, "MJPG");
  InputOptions io;
  io.path = dir / "clip.avi";
  const Inputs video = open_inputs(io);
  EXPECT_EQ(video.kind, InputKind::Video);
  ASSERT_EQ(video.emitted(), 3u);
  PipelineOptions po;
  po.out = dir / "out";
  po.progress = false;
  Pipeline p(epc::test::ctx(), checkpoint(), po);
  const RunSummary s = p.run(video);
  ASSERT_EQ(s.frames.size(), 3u);
  EXPECT_EQ(s.frames[2].key, "frame_000002");
  EXPECT_EQ(data::read_kitti_scalar_png(dir / "out/depth/frame_000001.png").width, 160);
  EXPECT_EQ(data::read_kitti_flow_png(dir / "out/flow/frame_000001.png").height, 64);
  EXPECT_FALSE(fs::exists(dir / "out/flow/frame_000002.png"));
  // One image: depth outputs only, keyed by its stem; the same recorded graphs serve it.
  io.path = *dir_ / "seq" / "img3.png";
  const RunSummary one = p.run(open_inputs(io));
  ASSERT_EQ(one.frames.size(), 1u);
  EXPECT_EQ(one.frames[0].outputs,
            (std::vector<std::string>{"depth/img3.png", "depth_color/img3.png", "disp/img3.png"}));
}

// A file that is not a checkpoint of this network, in three ways.
TEST_F(PipelineTest, ForeignCheckpointsAreRefused) {
  TempDir dir("pipeline_bad_ckpt");
  PipelineOptions po;
  po.out = dir / "out";
  auto error_of = [&](const fs::path& ckpt) -> std::string {
    try {
      Pipeline p(epc::test::ctx(), ckpt, po);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  // 1. Weights of another width under this network's configuration.
  SafeTensors st = read_safetensors(checkpoint());
  nets::ModelConfig wider = test::tiny_config();
  wider.depth_width = 0.5;
  st.metadata[nets::kModelMetadataKey] = nets::to_json(wider).dump();
  write_safetensors(dir / "mismatch.safetensors", st);
  const std::string mismatch = error_of(dir / "mismatch.safetensors");
  EXPECT_NE(mismatch.find("depth."), std::string::npos) << mismatch;
  // 2. No model configuration at all (not written by epc-train).
  st.metadata.erase(nets::kModelMetadataKey);
  write_safetensors(dir / "plain.safetensors", st);
  EXPECT_NE(error_of(dir / "plain.safetensors").find("no model configuration"), std::string::npos);
  // 3. A truncated file.
  {
    std::ifstream in(checkpoint(), std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(dir / "cut.safetensors", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  }
  EXPECT_NE(error_of(dir / "cut.safetensors"), "");
  EXPECT_NE(error_of(dir / "missing.safetensors").find("file not found"), std::string::npos);
}

// The depth graph runs DepthNet without its edge decoder and with batch norm folded into the
// convolutions: the depth must be the model's own up to float rounding (nets/test_fold.cpp
// checks the folding with batch norm statistics far from the identity).
TEST_F(PipelineTest, DepthOfTheInferenceNetIsTheModelsDepth) {
  nets::Model model(epc::test::ctx(), test::tiny_config());
  model.load(checkpoint());
  InferenceNets nets(epc::test::ctx(), model);
  DepthGraph graph(epc::test::ctx(), nets, 2);
  std::vector<NetImage> images(2, NetImage(size_t(3 * 64 * 128)));
  for (size_t i = 0; i < images[0].size(); ++i) {
    images[0][i] = float((i * 7919) % 256) / 255.0f;
    images[1][i] = float((i * 104729 + 13) % 256) / 255.0f;
  }
  const std::vector<data::Map> depth = graph.run({&images[0], &images[1]});
  Graph g(epc::test::ctx());
  const Tensor x = g.input({2, 3, 64, 128}, "x");
  const Tensor full = model.depth().forward(g, x, nets::Mode::Infer).depth[0];  // with the edge decoder and batch norm
  g.fetch(full);
  std::vector<float> both = images[0];
  both.insert(both.end(), images[1].begin(), images[1].end());
  g.set_input(x, both);
  g.run();
  const std::vector<float> ref = g.read(full);  // [2,2,64,128]: channel 0 is the input's view
  const size_t plane = 64 * 128;
  for (size_t n = 0; n < 2; ++n)
    for (size_t p = 0; p < plane; ++p)
      ASSERT_NEAR(depth[n].data[p], ref[n * 2 * plane + p], 1e-4 * ref[n * 2 * plane + p]) << n << " " << p;
}

// A damaged frame in the middle of a folder stops the run with the file's name.
TEST_F(PipelineTest, TruncatedFrameNamesTheFile) {
  TempDir dir("pipeline_truncated");
  fs::create_directories(dir / "seq");
  for (int i = 0; i < 3; ++i) fs::copy_file(*dir_ / "seq" / ("img" + std::to_string(i) + ".png"), dir / "seq" / ("img" + std::to_string(i) + ".png"));
  fs::resize_file(dir / "seq/img1.png", fs::file_size(dir / "seq/img1.png") / 2);
  PipelineOptions po;
  po.out = dir / "out";
  po.progress = false;
  po.depth_only = true;
  Pipeline p(epc::test::ctx(), checkpoint(), po);
  InputOptions io;
  io.path = dir / "seq";
  try {
    p.run(open_inputs(io));
    FAIL() << "a truncated PNG was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("img1.png"), std::string::npos) << e.what();
  }
}

TEST_F(PipelineTest, SizeMustBeAMultipleOf64) {
  PipelineOptions po;
  po.out = *dir_ / "never";
  po.width = 100;
  po.height = 64;
  try {
    Pipeline p(epc::test::ctx(), checkpoint(), po);
    FAIL() << "100x64 accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("multiples of 64"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace epc::infer
