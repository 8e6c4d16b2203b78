#include "infer/graphs.hpp"

#include <algorithm>
#include <cstring>
#include <string>

#include "engine/error.hpp"
#include "engine/ops/concat.hpp"
#include "engine/ops/elementwise.hpp"
#include "nets/fold.hpp"
#include "nets/pair_forward.hpp"

namespace epc::infer {
namespace {

void check_batch(size_t n, int batch, const char* what) {
  if (n == 0 || n > size_t(batch))
    throw Error(std::string(what) + ": got " + std::to_string(n) + " frames for a graph of batch " +
                std::to_string(batch));
}

// Copies `count` floats of item i (or of the last item where i is past the end) into slot i.
template <class Get>
void pack(std::vector<float>& dst, size_t slot_floats, int batch, size_t items, size_t offset_slots, Get get) {
  for (size_t i = 0; i < size_t(batch); ++i) {
    const std::vector<float>& src = get(std::min(i, items - 1));
    if (src.size() != slot_floats)
      throw Error("inference graph: an input holds " + std::to_string(src.size()) + " values, expected " +
                  std::to_string(slot_floats));
    std::memcpy(dst.data() + (offset_slots + i) * slot_floats, src.data(), slot_floats * sizeof(float));
  }
}

data::Map plane_of(const std::vector<float>& all, size_t item, int channels, int width, int height) {
  data::Map m(width, height, channels);
  const size_t n = m.data.size();
  std::memcpy(m.data.data(), all.data() + item * n, n * sizeof(float));
  return m;
}

}  // namespace

void freeze(nets::Model& model) {
  for (ParameterSet* ps : {&model.geometry_params(), &model.flow_params()})
    for (Tensor p : ps->params()) p.set_requires_grad(false);
}

InferenceNets::InferenceNets(Context& ctx, const nets::Model& model) : model_(model), params_(ctx) {
  nets::DepthNetConfig depth = model.depth().config();
  depth.edges = false;
  depth.batch_norm = false;
  nets::MotionNetConfig motion = model.motion().config();
  motion.batch_norm = false;
  depth_ = std::make_unique<nets::DepthNet>(params_, depth);
  motion_ = std::make_unique<nets::MotionNet>(params_, motion);
  params_.materialize();
  nets::fold_batch_norm(ctx, model.geometry_params(), params_);
  for (Tensor t : params_.params()) t.set_requires_grad(false);
}

DepthGraph::DepthGraph(Context& ctx, const InferenceNets& nets, int batch, GraphOptions options)
    : graph_(ctx, options), batch_(batch), width_(int(nets.config().width)), height_(int(nets.config().height)) {
  if (batch < 1) throw Error("--batch must be >= 1");
  image_ = graph_.input({batch, 3, height_, width_}, "infer.image");
  const nets::DepthOutput out = nets.depth().forward(graph_, image_, nets::Mode::Infer);
  depth_ = ops::slice_channels(graph_, out.depth[0], 0, 1);  // the view of the input image itself
  graph_.fetch(depth_);
  graph_.finish();
  staging_.resize(size_t(image_.numel()));
}

std::vector<data::Map> DepthGraph::run(const std::vector<const NetImage*>& images) {
  check_batch(images.size(), batch_, "depth graph");
  const size_t slot = size_t(3) * size_t(width_) * size_t(height_);
  pack(staging_, slot, batch_, images.size(), 0, [&](size_t i) -> const std::vector<float>& { return *images[i]; });
  graph_.set_input(image_, staging_);
  graph_.run();
  ++replays_;
  const std::vector<float> depth = graph_.read(depth_);
  std::vector<data::Map> out;
  for (size_t i = 0; i < images.size(); ++i) out.push_back(plane_of(depth, i, 1, width_, height_));
  return out;
}

PairGraph::PairGraph(Context& ctx, const InferenceNets& nets, int batch, GraphOptions options)
    : graph_(ctx, options),
      batch_(batch),
      width_(int(nets.config().width)),
      height_(int(nets.config().height)),
      two_sources_(nets.config().sources >= 2),
      has_mask_(nets.config().mask) {
  if (batch < 1) throw Error("--batch must be >= 1");
  const int64_t B = batch, H = height_, W = width_;
  Graph& g = graph_;
  // Only F_t->t+1: the parse needs F_t+1->t for the visibility V alone, which is no output.
  image_t_ = g.input({B, 3, H, W}, "infer.image_t");
  image_next_ = g.input({B, 3, H, W}, "infer.image_next");
  if (two_sources_) prev_ = g.input({B, 3, H, W}, "infer.image_prev");
  depth_t_ = g.input({B, 1, H, W}, "infer.depth_t");
  depth_next_ = g.input({B, 1, H, W}, "infer.depth_next");
  intrinsics_ = g.input({B, 4}, "infer.intrinsics");

  const nets::PairInputs in{.target = image_t_, .next = image_next_, .prev = prev_, .depth_t = depth_t_,
                            .depth_next = depth_next_, .K = intrinsics_};
  const nets::PairOutputs out = nets::pair_forward(g, nets.flow(), nets.motion(), in, {.rigid_error = true});
  transform_ = out.transform;
  flow_ = out.flow_ts;
  object_ = out.parse.object;
  depth_warped_ = out.parse.depth_s_warped;
  error_ = out.rigid_error;
  mask_ = out.mask;
  for (const Tensor& t : {transform_, flow_, object_, depth_warped_, error_}) g.fetch(t);
  if (has_mask_) g.fetch(mask_);
  g.finish();
  staging_.resize(size_t(image_t_.numel()));
}

std::vector<PairResult> PairGraph::run(const std::vector<PairFrame>& frames) {
  check_batch(frames.size(), batch_, "pair graph");
  const size_t n = frames.size();
  const size_t image = size_t(3) * size_t(width_) * size_t(height_), plane = size_t(width_) * size_t(height_);
  Graph& g = graph_;
  auto frame = [&](size_t i) -> const PairFrame& { return frames[std::min(i, n - 1)]; };
  pack(staging_, image, batch_, n, 0, [&](size_t i) -> const std::vector<float>& { return *frame(i).image_t; });
  g.set_input(image_t_, staging_);
  pack(staging_, image, batch_, n, 0, [&](size_t i) -> const std::vector<float>& { return *frame(i).image_next; });
  g.set_input(image_next_, staging_);
  std::vector<float> buf(size_t(batch_) * image);
  if (two_sources_) {
    pack(buf, image, batch_, n, 0, [&](size_t i) -> const std::vector<float>& { return *frame(i).image_prev; });
    g.set_input(prev_, buf);
  }
  buf.resize(size_t(batch_) * plane);
  pack(buf, plane, batch_, n, 0, [&](size_t i) -> const std::vector<float>& { return frame(i).depth_t->data; });
  g.set_input(depth_t_, buf);
  pack(buf, plane, batch_, n, 0, [&](size_t i) -> const std::vector<float>& { return frame(i).depth_next->data; });
  g.set_input(depth_next_, buf);
  std::vector<float> k(size_t(batch_) * 4);
  for (size_t i = 0; i < size_t(batch_); ++i) {
    const data::Intrinsics& ki = frame(i).k;
    const float v[4] = {float(ki.fx), float(ki.fy), float(ki.cx), float(ki.cy)};
    std::copy(v, v + 4, k.begin() + long(4 * i));
  }
  g.set_input(intrinsics_, k);
  g.run();
  ++replays_;

  const std::vector<float> T = g.read(transform_), flow = g.read(flow_), object = g.read(object_),
                           warped = g.read(depth_warped_), error = g.read(error_);
  const std::vector<float> mask = has_mask_ ? g.read(mask_) : std::vector<float>{};
  std::vector<PairResult> out(n);
  for (size_t i = 0; i < n; ++i) {
    PairResult& r = out[i];
    for (size_t e = 0; e < 16; ++e) r.transform.matrix()(e / 4, e % 4) = double(T[16 * i + e]);
    r.flow = plane_of(flow, i, 2, width_, height_);
    r.object_motion = plane_of(object, i, 3, width_, height_);
    r.depth_next_warped = plane_of(warped, i, 1, width_, height_);
    if (has_mask_) r.mask = plane_of(mask, i, 1, width_, height_);
    r.rigid_error = plane_of(error, i, 1, width_, height_);
  }
  return out;
}

}  // namespace epc::infer
