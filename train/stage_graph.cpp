#include "train/stage_graph.hpp"

#include <algorithm>
#include <array>

#include "engine/error.hpp"
#include "engine/ops/concat.hpp"
#include "engine/ops/elementwise.hpp"
#include "engine/ops/reduce.hpp"
#include "engine/ops/resize.hpp"
#include "hmp/geometry.hpp"
#include "nets/pair_forward.hpp"
#include "train/losses.hpp"

namespace epc::train {

using namespace epc::ops;

ParameterSet& parameters(nets::Model& model, ParamGroup group) {
  return group == ParamGroup::Flow ? model.flow_params() : model.geometry_params();
}

// Device inputs of one step. Networks see the (colour-jittered) images, losses the plain ones.
struct StageGraph::Inputs {
  Views net;
  // Per view-synthesis scale s (native resolution): the loss images resized to 1/2^s and the
  // intrinsics there; index 0 is the input size (the plain images and K themselves).
  std::vector<ScaleViews> loss;
  StereoPoses stereo;
  // spec.stacked_pair: [I_t; I_t+1] and [I_t+1; I_t]; net.target and net.next are views of pair_ts.
  Tensor pair_ts, pair_st;
};

namespace {

Tensor channel(Graph& g, const Tensor& x, int c) { return slice_channels(g, x, c, 1); }
Tensor weighted(Graph& g, const Tensor& x, float w) { return w == 1.0f ? x : scale(g, x, w); }

}  // namespace

StageGraph::StageGraph(Context& ctx, nets::Model& model, const TrainConfig& config, const StageSpec& spec, Adam& adam,
                       StageGraphOptions options)
    : model_(model), config_(config), spec_(spec), g_(ctx, GraphOptions{options.profile}),
      update_(ctx, GraphOptions{options.profile}), in_(std::make_unique<Inputs>()) {
  // The flow stage's rigid-flow target needs MotionNet, and so I_t-1.
  reads_prev_ = spec.temporal_prev || (spec.stage == Stage::Flow && config.loss.flow_rigid > 0);
  if (reads_prev_ && model.config().sources != 2)
    throw Error(std::string("stage ") + spec.name + ": training needs MotionNet with two sources (t-1, t+1); the model has " +
                std::to_string(model.config().sources));
  batch_ = (config.*spec.schedule).batch;
  stereo_ = uses_stereo(config, spec);
  // Only the stage's own set learns; the other is a constant of this graph.
  for (ParamGroup group : {ParamGroup::Geometry, ParamGroup::Flow})
    for (Tensor p : parameters(model, group).params()) p.set_requires_grad(group == spec.trains);  // shared handles
  g_.use_parameters(parameters(model, spec.trains));

  record_inputs();
  if (spec.stage == Stage::DepthMotion) record_depth_motion();
  else if (spec.stage == Stage::Flow) record_flow();
  else record_hmp();

  // total = sum of weighted terms (terms_ holds the unweighted values for the log).
  g_.fetch(total_);
  for (const auto& t : terms_) g_.fetch(t.second);
  g_.backward(total_);
  adam.record_step(update_);
}

StageGraph::~StageGraph() = default;

void StageGraph::record_inputs() {
  const int64_t n = batch_, h = config_.model.height, w = config_.model.width;
  const Shape img{n, 3, h, w};
  Inputs& in = *in_;
  Views& net = in.net;
  if (spec_.stacked_pair) {
    const Shape pair{2 * n, 3, h, w};
    in.pair_ts = g_.input(pair, "target_next");
    in.pair_st = g_.input(pair, "next_target");
    net.target = slice_batch(g_, in.pair_ts, 0, n);
    net.next = slice_batch(g_, in.pair_ts, n, n);
  } else {
    net.target = g_.input(img, "target");
    net.next = g_.input(img, "next");
  }
  if (reads_prev_) net.prev = g_.input(img, "prev");
  if (stereo_) net.stereo = g_.input(img, "stereo");
  const bool plain = config_.data.augment;
  Views scale0;
  scale0.target = plain ? g_.input(img, "target_plain") : net.target;
  scale0.next = plain ? g_.input(img, "next_plain") : net.next;
  if (net.prev.defined()) scale0.prev = plain ? g_.input(img, "prev_plain") : net.prev;
  if (stereo_) scale0.stereo = plain ? g_.input(img, "stereo_plain") : net.stereo;
  in.loss.push_back({scale0, g_.input(Shape{n, 4}, "intrinsics")});
  if (stereo_) {
    in.stereo.to_stereo = g_.input(Shape{n, 4, 4}, "T_target_to_stereo");
    in.stereo.from_stereo = g_.input(Shape{n, 4, 4}, "T_stereo_to_target");
  }
  // The view-synthesis scales at their own resolution (without loss.upsample_scales).
  if (spec_.stage == Stage::Flow || config_.loss.upsample_scales) return;
  for (int s = 1; s < config_.loss.scales; ++s) {
    const int64_t hs = h >> s, ws = w >> s;
    ScaleViews v;
    v.K = g_.input(Shape{n, 4}, "intrinsics_scale" + std::to_string(s));
    auto resized = [&](const Tensor& x) { return x.defined() ? resize_bilinear(g_, x, hs, ws) : Tensor(); };
    v.images = {resized(scale0.target), resized(scale0.prev), resized(scale0.next), resized(scale0.stereo)};
    in.loss.push_back(v);
  }
}

void StageGraph::add_term(const std::string& name, const Tensor& value, float weight) {
  log_term(name, value);
  const Tensor w = weighted(g_, value, weight);
  total_ = total_.defined() ? add(g_, total_, w) : w;
}

void StageGraph::log_term(const std::string& name, const Tensor& value) { terms_.emplace_back(name, value); }

Tensor StageGraph::dne_term(const Tensor& depth, const Tensor& edges, const std::string& tag) {
  const DneLoss d = dne_loss(g_, depth, edges, in_->loss[0].K, config_.loss);
  log_term("dne_depth" + tag, d.depth);
  log_term("dne_normal" + tag, d.normal);
  log_term("dne_edge" + tag, d.edge);
  return d.total;
}

void StageGraph::record_depth_motion() {
  const Inputs& in = *in_;
  const LossConfig& l = config_.loss;
  const nets::DepthOutput d = model_.depth().forward(g_, in.net.target, nets::Mode::Train);
  const nets::MotionOutput m = model_.motion().forward(g_, in.net.target, {in.net.prev, in.net.next}, nets::Mode::Train);
  add_term("vs", view_synthesis_loss(g_, in.loss, d.depth, m.pose, in.stereo, {}, l), l.vs);
  const Tensor d_t = channel(g_, d.depth[0], 0);
  add_term("dne", dne_term(d_t, d.edges[0], ""), l.dne);
  if (l.disparity_smoothness > 0)
    add_term("disp_smooth", disparity_smoothness_loss(g_, d_t, in.loss[0].images.target), l.disparity_smoothness);
}

void StageGraph::record_flow() {
  const Inputs& in = *in_;
  // Both directions as one batch of 2N: [F_t->t+1; F_t+1->t] at every level.
  const int64_t n = batch_;
  const nets::FlowOutput both = model_.flow().forward(g_, in.pair_ts, in.pair_st);
  const Tensor f_ts = slice_batch(g_, both.full, 0, n), f_st = slice_batch(g_, both.full, n, n);
  FlowLevels levels;
  for (int l = 0; l < std::min<int>(config_.loss.flow_levels, int(both.levels.size())); ++l) {
    levels.ts.push_back(slice_batch(g_, both.levels[size_t(l)], 0, n));
    levels.st.push_back(slice_batch(g_, both.levels[size_t(l)], n, n));
  }
  const FlowLoss f = flow_loss(g_, in.loss[0].images, f_ts, f_st, config_.loss, levels);
  add_term("flow_photo", f.photometric, 1.0f);
  add_term("flow_smooth", f.smoothness, config_.loss.flow_smoothness);
  if (config_.loss.flow_rigid > 0) {
    // The geometry set is a constant here: its rigid flow of t -> t+1 from the jittered images
    // the networks see, scored on the plain ones.
    const Tensor d_t = channel(g_, model_.depth().forward(g_, in.net.target, nets::Mode::Infer).depth[0], 0);
    const nets::MotionOutput m = model_.motion().forward(g_, in.net.target, {in.net.prev, in.net.next}, nets::Mode::Infer);
    const Tensor T = hmp::pose_vec2mat(g_, m.pose[nets::next_source(model_.motion().config())]);
    const Views& v = in.loss[0].images;
    add_term("flow_rigid", rigid_flow_distillation(g_, v.target, v.next, d_t, T, in.loss[0].K, f_ts, config_.loss),
             config_.loss.flow_rigid);
  }
  log_term("occluded", f.occluded);
}

void StageGraph::record_hmp() {
  const Inputs& in = *in_;
  const LossConfig& l = config_.loss;
  const int64_t n = batch_;
  // D_t and D_t+1: one batch of 2N, split per scale.
  nets::DepthOutput dt, ds;
  const nets::DepthOutput both = model_.depth().forward(g_, in.pair_ts, nets::Mode::Train);
  for (const Tensor& d : both.depth) {
    dt.depth.push_back(slice_batch(g_, d, 0, n));
    ds.depth.push_back(slice_batch(g_, d, n, n));
  }
  for (const Tensor& e : both.edges) {
    dt.edges.push_back(slice_batch(g_, e, 0, n));
    ds.edges.push_back(slice_batch(g_, e, n, n));
  }
  // Braced initialisers run in order: D_t's slice is recorded before D_t+1's.
  const nets::PairInputs pair{.target = in.net.target,
                              .next = in.net.next,
                              .prev = in.net.prev,
                              .pair_ts = in.pair_ts,
                              .pair_st = in.pair_st,
                              .depth_t = channel(g_, dt.depth[0], 0),
                              .depth_next = channel(g_, ds.depth[0], 0),
                              .K = in.loss[0].K};
  // The frozen FlowNet (its parameters require no gradient here).
  const nets::PairOutputs p = nets::pair_forward(g_, model_.flow(), model_.motion(), pair, {.mode = nets::Mode::Train});

  const HmpLoss h =
      hmp_loss(g_, pair.depth_t, dt.edges[0], p.parse, p.flow_ts, p.flow_st, p.mask, l, p.transform, pair.K,
               pair.target, pair.next);
  add_term("st", h.st, l.st);
  add_term("ms", h.ms, l.ms);
  add_term("vis", h.vis, l.vis);
  if (h.seg.defined()) add_term("seg", h.seg, l.seg);
  const MovingPixels moving = l.explain_moving ? MovingPixels{p.mask, p.flow_ts} : MovingPixels{};
  add_term("vs", view_synthesis_loss(g_, in.loss, dt.depth, p.motion.pose, in.stereo, moving, l), l.vs);
  // D_t+1's terms are recorded first, as this step always has: the order fixes the rounding of
  // the gradients that both add into.
  const Tensor dne_next = dne_term(pair.depth_next, ds.edges[0], "_s");
  add_term("dne", add(g_, dne_term(pair.depth_t, dt.edges[0], ""), dne_next), l.dne);
  log_term("mask_mean", mean(g_, p.mask));
}

void StageGraph::set_batch(const data::Batch& b) {
  if (b.n != batch_ || b.height != config_.model.height || b.width != config_.model.width)
    throw Error("training step: batch of " + std::to_string(b.n) + " at " + std::to_string(b.width) + "x" +
                std::to_string(b.height) + ", the step expects " + std::to_string(batch_) + " at " +
                std::to_string(config_.model.width) + "x" + std::to_string(config_.model.height));
  const Inputs& in = *in_;
  const Views& net = in.net;
  const Views& plain_views = in.loss[0].images;
  const bool plain = config_.data.augment;
  const std::vector<float>& next = b.sources.at(1);
  if (spec_.stacked_pair) {
    pair_host_.assign(b.target.begin(), b.target.end());
    pair_host_.insert(pair_host_.end(), next.begin(), next.end());
    g_.set_input(in.pair_ts, pair_host_);
    pair_host_.assign(next.begin(), next.end());
    pair_host_.insert(pair_host_.end(), b.target.begin(), b.target.end());
    g_.set_input(in.pair_st, pair_host_);
  } else {
    g_.set_input(net.target, b.target);
    g_.set_input(net.next, next);
  }
  if (plain) {
    g_.set_input(plain_views.target, b.target_plain);
    g_.set_input(plain_views.next, b.sources_plain.at(1));
  }
  if (net.prev.defined()) {
    g_.set_input(net.prev, b.sources.at(0));
    if (plain) g_.set_input(plain_views.prev, b.sources_plain.at(0));
  }
  if (stereo_) {
    if (b.stereo.empty()) throw Error("training step: the stereo configuration needs stereo images in the batch");
    g_.set_input(net.stereo, b.stereo);
    if (plain) g_.set_input(plain_views.stereo, b.stereo_plain);
    // X_c = X_t - (b, 0, 0): the stereo camera sits at x = stereo_tx in the target's frame.
    stereo_pose_host_.assign(size_t(batch_) * 16, 0.0f);
    stereo_pose_inv_host_.assign(size_t(batch_) * 16, 0.0f);
    for (int i = 0; i < batch_; ++i) {
      float* a = &stereo_pose_host_[size_t(i) * 16];
      float* c = &stereo_pose_inv_host_[size_t(i) * 16];
      for (int k = 0; k < 4; ++k) a[k * 5] = c[k * 5] = 1.0f;
      a[3] = -b.stereo_tx[size_t(i)];
      c[3] = b.stereo_tx[size_t(i)];
    }
    g_.set_input(in.stereo.to_stereo, stereo_pose_host_);
    g_.set_input(in.stereo.from_stereo, stereo_pose_inv_host_);
  }
  g_.set_input(in.loss[0].K, b.intrinsics);
  // Intrinsics of the 1/2^s scales with pixel centres at integers: f' = f / 2^s,
  // c' = (c + 0.5) / 2^s - 0.5 (as the loader scales them).
  for (size_t s = 1; s < in.loss.size(); ++s) {
    const float f = 1.0f / float(1 << s);
    k_scale_host_.resize(b.intrinsics.size());
    for (size_t i = 0; i < b.intrinsics.size(); i += 4) {
      k_scale_host_[i] = b.intrinsics[i] * f;
      k_scale_host_[i + 1] = b.intrinsics[i + 1] * f;
      k_scale_host_[i + 2] = (b.intrinsics[i + 2] + 0.5f) * f - 0.5f;
      k_scale_host_[i + 3] = (b.intrinsics[i + 3] + 0.5f) * f - 0.5f;
    }
    g_.set_input(in.loss[s].K, k_scale_host_);
  }
}

void StageGraph::run_gradients() { g_.run(); }
void StageGraph::run_update() { update_.run(); }

std::vector<OpProfile> StageGraph::profile() const {
  std::vector<OpProfile> rows = g_.profile();
  for (const OpProfile& r : update_.profile()) rows.push_back(r);
  std::sort(rows.begin(), rows.end(), [](const OpProfile& a, const OpProfile& b) { return a.ms > b.ms; });
  return rows;
}

std::vector<std::string> StageGraph::term_names() const {
  std::vector<std::string> names;
  for (const auto& t : terms_) names.push_back(t.first);
  return names;
}

StepLosses StageGraph::losses() {
  StepLosses out;
  out.total = g_.read(total_).at(0);
  for (const auto& [name, t] : terms_) out.terms.emplace_back(name, g_.read(t).at(0));
  return out;
}

}  // namespace epc::train
