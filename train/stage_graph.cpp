#include "train/stage_graph.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "engine/error.hpp"
#include "engine/ops/concat.hpp"
#include "engine/ops/elementwise.hpp"
#include "engine/ops/reduce.hpp"
#include "engine/ops/resize.hpp"
#include "engine/ops/warp.hpp"
#include "hmp/geometry.hpp"
#include "hmp/losses.hpp"
#include "hmp/motion_parser.hpp"
#include "hmp/normals.hpp"
#include "hmp/photometric.hpp"
#include "hmp/smoothness.hpp"
#include "hmp/visibility.hpp"

namespace epc::train {

using namespace epc::ops;

const char* stage_name(Stage s) {
  switch (s) {
    case Stage::DepthMotion: return "depth_motion";
    case Stage::Flow: return "flow";
    case Stage::Hmp: return "hmp";
  }
  return "?";
}

const StageConfig& stage_config(const TrainConfig& c, Stage s) {
  return s == Stage::DepthMotion ? c.depth_motion : s == Stage::Flow ? c.flow : c.hmp_stage;
}

data::LoaderOptions loader_options(const TrainConfig& c, Stage s) {
  const StageConfig& sc = stage_config(c, s);
  data::LoaderOptions o;
  o.batch_size = sc.batch;
  o.width = int(c.model.width);
  o.height = int(c.model.height);
  o.shuffle = true;
  o.seed = c.seed * 1000003ull + uint64_t(s);
  o.augment = c.data.augment;
  o.stereo = c.stereo && s != Stage::Flow;
  o.keep_unjittered = c.data.augment;
  o.threads = c.data.threads;
  return o;
}

// Device inputs of one step. Networks see the (colour-jittered) images, losses the plain ones.
struct StageGraph::Inputs {
  Tensor target, prev, next, stereo;                    // network inputs
  Tensor target_plain, prev_plain, next_plain, stereo_plain;  // loss images (may alias)
  Tensor K;                                             // [N,4]
  // Per view-synthesis scale s (native resolution): intrinsics at 1/2^s and the loss images
  // resized to it; index 0 is the input size (K and the *_plain images themselves).
  std::vector<Tensor> K_scale;
  std::vector<std::array<Tensor, 4>> images_scale;      // target, prev, next, stereo
  Tensor T_stereo, T_stereo_inv;                        // [N,4,4]: target -> stereo camera and back
  // Flow and hmp stages: [I_t; I_t+1] and [I_t+1; I_t] stacked along N, so that both flow
  // directions (and both depths) run as one batch; target and next are views of pair_ts.
  Tensor pair_ts, pair_st;
};

namespace {

Tensor channel(Graph& g, const Tensor& x, int c) { return slice_channels(g, x, c, 1); }

Tensor resize_to(Graph& g, const Tensor& x, int64_t h, int64_t w) {
  return x.shape()[2] == h && x.shape()[3] == w ? x : resize_bilinear(g, x, h, w);
}

// x / mean(x): the depth regularisers act on mean-normalised depth so that their weights do
// not depend on the scene's scale (monodepth2 normalises disparity the same way).
Tensor mean_normalised(Graph& g, const Tensor& x) {
  return div(g, x, reshape(g, mean(g, x), Shape{1, 1, 1, 1}));
}

Tensor weighted(Graph& g, const Tensor& x, float w) { return w == 1.0f ? x : scale(g, x, w); }

}  // namespace

StageGraph::StageGraph(Context& ctx, nets::Model& model, const TrainConfig& config, Stage stage, Adam& adam,
                       bool profile)
    : model_(model), config_(config), stage_(stage), g_(ctx, GraphOptions{profile}),
      in_(std::make_unique<Inputs>()) {
  batch_ = stage_config(config, stage).batch;
  stereo_ = config.stereo && stage != Stage::Flow;
  // Only the stage's own set learns; the other is a constant of this graph.
  for (Tensor p : model.geometry_params().params()) p.set_requires_grad(stage != Stage::Flow);  // shared handles
  for (Tensor p : model.flow_params().params()) p.set_requires_grad(stage == Stage::Flow);
  g_.use_parameters(stage == Stage::Flow ? model.flow_params() : model.geometry_params());

  const int64_t n = batch_, h = config.model.height, w = config.model.width;
  const Shape img{n, 3, h, w};
  Inputs& in = *in_;
  if (stage == Stage::DepthMotion) {
    in.target = g_.input(img, "target");
    in.next = g_.input(img, "next");
  } else {
    const Shape pair{2 * n, 3, h, w};
    in.pair_ts = g_.input(pair, "target_next");
    in.pair_st = g_.input(pair, "next_target");
    in.target = slice_batch(g_, in.pair_ts, 0, n);
    in.next = slice_batch(g_, in.pair_ts, n, n);
  }
  if (stage != Stage::Flow) in.prev = g_.input(img, "prev");
  if (stereo_) in.stereo = g_.input(img, "stereo");
  const bool plain = config.data.augment;
  in.target_plain = plain ? g_.input(img, "target_plain") : in.target;
  in.next_plain = plain ? g_.input(img, "next_plain") : in.next;
  if (stage != Stage::Flow) in.prev_plain = plain ? g_.input(img, "prev_plain") : in.prev;
  if (stereo_) in.stereo_plain = plain ? g_.input(img, "stereo_plain") : in.stereo;
  in.K = g_.input(Shape{n, 4}, "intrinsics");
  if (stereo_) {
    in.T_stereo = g_.input(Shape{n, 4, 4}, "T_target_to_stereo");
    in.T_stereo_inv = g_.input(Shape{n, 4, 4}, "T_stereo_to_target");
  }

  in.K_scale.push_back(in.K);
  in.images_scale.push_back({in.target_plain, in.prev_plain, in.next_plain, in.stereo_plain});
  if (stage != Stage::Flow && !config.loss.upsample_scales)
    for (int s = 1; s < config.loss.scales; ++s) {
      const int64_t hs = h >> s, ws = w >> s;
      in.K_scale.push_back(g_.input(Shape{n, 4}, "intrinsics_scale" + std::to_string(s)));
      std::array<Tensor, 4> im;
      for (int i = 0; i < 4; ++i)
        if (in.images_scale[0][size_t(i)].defined()) im[size_t(i)] = resize_bilinear(g_, in.images_scale[0][size_t(i)], hs, ws);
      in.images_scale.push_back(im);
    }

  if (stage == Stage::DepthMotion) record_depth_motion(in);
  else if (stage == Stage::Flow) record_flow(in);
  else record_hmp(in);

  // total = sum of weighted terms (terms_ holds the unweighted values for the log).
  g_.fetch(total_);
  for (const auto& t : terms_) g_.fetch(t.second);
  g_.backward(total_);
  adam.record_step(g_);
}

StageGraph::~StageGraph() = default;

void StageGraph::add_term(const std::string& name, const Tensor& value, float weight) {
  terms_.emplace_back(name, value);
  const Tensor w = weighted(g_, value, weight);
  total_ = total_.defined() ? add(g_, total_, w) : w;
}

Tensor StageGraph::view_synthesis(const Inputs& in, const std::vector<Tensor>& depth_scales,
                                  const std::vector<Tensor>& poses, const Moving& moving) {
  const int64_t h = config_.model.height, w = config_.model.width;
  const float beta = config_.loss.beta;
  const bool upsample = config_.loss.upsample_scales;
  std::vector<Tensor> T;
  for (const Tensor& p : poses) T.push_back(hmp::pose_vec2mat(g_, p));
  Tensor sum;
  auto add_loss = [&](const Tensor& error, const Tensor& valid) {
    const Tensor l = hmp::masked_mean(g_, error, valid);
    sum = sum.defined() ? add(g_, sum, l) : l;
  };
  auto rigid_error = [&](const Tensor& target, const Tensor& source, const Tensor& depth, const Tensor& transform,
                         const Tensor& K, Tensor* valid) {
    return hmp::photometric_map(g_, target, hmp::inverse_warp(g_, source, depth, transform, K, valid), beta);
  };
  const int scales = std::min<int>(config_.loss.scales, int(depth_scales.size()));
  for (int s = 0; s < scales; ++s) {
    const Tensor d = depth_scales[size_t(s)];  // [N,2,h_s,w_s]: left (target) and right view
    const size_t at = upsample ? 0 : size_t(s);
    const auto& im = in.images_scale[at];  // target, prev, next, stereo at the loss resolution
    const Tensor& K = in.K_scale[at];
    auto resolution = [&](const Tensor& x) { return upsample ? resize_to(g_, x, h, w) : x; };
    const Tensor dt = resolution(channel(g_, d, 0));
    // Moving pixels (docs/training.md): source t+1 is explained per pixel by the rigid motion
    // with weight 1 - S and by the flow with weight S, so S rises where the flow explains I_t
    // better than (D_t, T) and a moving object's depth is not pulled toward a rigid
    // explanation; source t-1 has no flow and drops the pixels S marks (S held constant).
    Tensor S, flow_error;
    if (moving.mask.defined()) {
      const int64_t hs = im[0].shape()[2], ws = im[0].shape()[3];
      S = resize_to(g_, moving.mask, hs, ws);
      const Tensor f = scale(g_, resize_to(g_, moving.flow, hs, ws), float(ws) / float(w));
      flow_error = hmp::photometric_map(g_, im[0], flow_warp(g_, im[2], f), beta);
    }
    for (size_t j = 0; j < T.size(); ++j) {
      Tensor valid;
      Tensor error = rigid_error(im[0], im[1 + j], dt, T[j], K, &valid);
      if (S.defined())
        error = j == 1 ? add(g_, mul(g_, affine(g_, S, -1.0f, 1.0f), error), mul(g_, S, flow_error))
                       : mul(g_, affine(g_, stop_gradient(g_, S), -1.0f, 1.0f), error);
      add_loss(error, valid);
    }
    if (stereo_) {
      Tensor valid;
      Tensor error = rigid_error(im[0], im[3], dt, in.T_stereo, K, &valid);
      add_loss(error, valid);
      // The other direction of the stereo pair: the right view's depth (channel 1) synthesises
      // the right image from the target with the known inverse pose.
      error = rigid_error(im[3], im[0], resolution(channel(g_, d, 1)), in.T_stereo_inv, K, &valid);
      add_loss(error, valid);
    }
  }
  return scale(g_, sum, 1.0f / float(scales));
}

Tensor StageGraph::dne(const Tensor& depth, const Tensor& edges, const Tensor& K, const std::string& tag) {
  const LossConfig& l = config_.loss;
  const hmp::DneTerms t = hmp::dne_losses(g_, mean_normalised(g_, depth), K, edges, l.edge_alpha);
  Tensor sum = add(g_, weighted(g_, t.depth, l.dne_depth), weighted(g_, t.normal, l.dne_normal));
  sum = add(g_, sum, weighted(g_, t.edge, l.dne_edge));
  terms_.emplace_back("dne_depth" + tag, t.depth);
  terms_.emplace_back("dne_normal" + tag, t.normal);
  terms_.emplace_back("dne_edge" + tag, t.edge);
  return sum;
}

void StageGraph::record_depth_motion(const Inputs& in) {
  const nets::DepthOutput d = model_.depth().forward(g_, in.target, true);
  const nets::MotionOutput m = model_.motion().forward(g_, in.target, {in.prev, in.next}, true);
  add_term("vs", view_synthesis(in, d.depth, m.pose), config_.loss.vs);
  const Tensor dt0 = channel(g_, d.depth[0], 0);
  add_term("dne", dne(dt0, d.edges[0], in.K, ""), config_.loss.dne);
  if (config_.loss.disparity_smoothness > 0)
    add_term("disp_smooth", hmp::smoothness(g_, mean_normalised(g_, reciprocal(g_, dt0)), in.target_plain, 1),
             config_.loss.disparity_smoothness);
}

std::pair<Tensor, Tensor> StageGraph::both_flows(const Inputs& in) {
  const Tensor flows = model_.flow().forward(g_, in.pair_ts, in.pair_st).full;  // [F_t->s; F_s->t]
  return {slice_batch(g_, flows, 0, batch_), slice_batch(g_, flows, batch_, batch_)};
}

void StageGraph::record_flow(const Inputs& in) {
  const float beta = config_.loss.beta;
  const auto [f_ts, f_st] = both_flows(in);
  // Visibility of view t's pixels in s from the range map of F_s->t (Wang et al. 2018).
  const Tensor v_t = hmp::visibility(g_, f_st), v_s = hmp::visibility(g_, f_ts);
  const Tensor l_t = hmp::masked_mean(g_, hmp::photometric_map(g_, in.target_plain, flow_warp(g_, in.next_plain, f_ts), beta), v_t);
  const Tensor l_s = hmp::masked_mean(g_, hmp::photometric_map(g_, in.next_plain, flow_warp(g_, in.target_plain, f_st), beta), v_s);
  add_term("flow_photo", add(g_, l_t, l_s), 1.0f);
  const Tensor smooth = add(g_, hmp::smoothness(g_, scale(g_, f_ts, 1.0f / 20.0f), in.target_plain, 1),
                            hmp::smoothness(g_, scale(g_, f_st, 1.0f / 20.0f), in.next_plain, 1));
  add_term("flow_smooth", smooth, config_.loss.flow_smoothness);
  terms_.emplace_back("occluded", affine(g_, mean(g_, v_t), -1.0f, 1.0f));
}

void StageGraph::record_hmp(const Inputs& in) {
  const LossConfig& l = config_.loss;
  const int64_t n = batch_;
  // D_t and D_s: one batch of 2N, split per scale.
  nets::DepthOutput dt, ds;
  const nets::DepthOutput both = model_.depth().forward(g_, in.pair_ts, true);
  for (const Tensor& d : both.depth) {
    dt.depth.push_back(slice_batch(g_, d, 0, n));
    ds.depth.push_back(slice_batch(g_, d, n, n));
  }
  for (const Tensor& e : both.edges) {
    dt.edges.push_back(slice_batch(g_, e, 0, n));
    ds.edges.push_back(slice_batch(g_, e, n, n));
  }
  const nets::MotionOutput m = model_.motion().forward(g_, in.target, {in.prev, in.next}, true);
  // The frozen FlowNet (its parameters require no gradient here).
  const auto [f_ts, f_st] = both_flows(in);

  const Tensor d_t = channel(g_, dt.depth[0], 0), d_s = channel(g_, ds.depth[0], 0);
  const Tensor T_ts = hmp::pose_vec2mat(g_, m.pose[1]);
  const hmp::MotionParse p = hmp::parse_motion(g_, d_t, d_s, f_ts, f_st, T_ts, in.K);
  const Tensor S = channel(g_, m.mask[0], 1);  // mask of the moving objects w.r.t. source t+1
  const Tensor one_minus_S = affine(g_, S, -1.0f, 1.0f);
  // The 3-D terms in units of the mean target depth: in metres a depth network lowers them by
  // shrinking the whole scene (docs/hmp.md, "scale").
  const Tensor unit = reshape(g_, reciprocal(g_, mean(g_, d_t)), Shape{1, 1, 1, 1});
  const Tensor background = mul(g_, p.background, unit), scene = mul(g_, p.scene_flow, unit);
  // L_st: V (1 - S) |M_b - M^_b|, M^_b = V (1 - S) M (eq. 3), the mean over x, y, z and pixels
  // (x3, the per-pixel L1 norm, was measured worse on moving objects: docs/training.md).
  // Only where the flows agree (forward-backward consistent, docs/training.md): a weak flow's
  // wrong correspondences would pull the depths instead.
  const Tensor reliable = mul(g_, p.visibility, hmp::flow_consistency(g_, f_ts, f_st));
  const Tensor st_weight = mul(g_, reliable, one_minus_S);
  add_term("st", mean(g_, mul(g_, abs(g_, sub(g_, background, scene)), st_weight)), l.st);
  // L_ms on M_d = V S (M - M_b) (eq. 1's object motion), kappa from the edges of I_t.
  const Tensor kappa = hmp::edge_affinity(g_, dt.edges[0], l.edge_alpha);
  add_term("ms", mean(g_, hmp::motion_smoothness(g_, mul(g_, p.object, unit), kappa, mul(g_, reliable, S))), l.ms);
  add_term("vis", mean(g_, hmp::neg_log_one_minus(g_, S)), l.vis);
  Moving moving;
  if (l.explain_moving) moving = {S, f_ts};
  add_term("vs", view_synthesis(in, dt.depth, m.pose, moving), l.vs);
  add_term("dne", add(g_, dne(d_t, dt.edges[0], in.K, ""), dne(d_s, ds.edges[0], in.K, "_s")), l.dne);
  terms_.emplace_back("mask_mean", mean(g_, S));
}

void StageGraph::set_batch(const data::Batch& b) {
  if (b.n != batch_ || b.height != config_.model.height || b.width != config_.model.width)
    throw Error("training step: batch of " + std::to_string(b.n) + " at " + std::to_string(b.width) + "x" +
                std::to_string(b.height) + ", the step expects " + std::to_string(batch_) + " at " +
                std::to_string(config_.model.width) + "x" + std::to_string(config_.model.height));
  Inputs& in = *in_;
  const bool plain = config_.data.augment;
  if (in.pair_ts.defined()) {
    pair_host_.assign(b.target.begin(), b.target.end());
    pair_host_.insert(pair_host_.end(), b.sources.at(1).begin(), b.sources.at(1).end());
    g_.set_input(in.pair_ts, pair_host_);
    pair_host_.assign(b.sources.at(1).begin(), b.sources.at(1).end());
    pair_host_.insert(pair_host_.end(), b.target.begin(), b.target.end());
    g_.set_input(in.pair_st, pair_host_);
  } else {
    g_.set_input(in.target, b.target);
    g_.set_input(in.next, b.sources.at(1));
  }
  if (plain) {
    g_.set_input(in.target_plain, b.target_plain);
    g_.set_input(in.next_plain, b.sources_plain.at(1));
  }
  if (in.prev.defined()) {
    g_.set_input(in.prev, b.sources.at(0));
    if (plain) g_.set_input(in.prev_plain, b.sources_plain.at(0));
  }
  if (stereo_) {
    if (b.stereo.empty()) throw Error("training step: the stereo configuration needs stereo images in the batch");
    g_.set_input(in.stereo, b.stereo);
    if (plain) g_.set_input(in.stereo_plain, b.stereo_plain);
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
    g_.set_input(in.T_stereo, stereo_pose_host_);
    g_.set_input(in.T_stereo_inv, stereo_pose_inv_host_);
  }
  g_.set_input(in.K, b.intrinsics);
  // Intrinsics of the 1/2^s scales with pixel centres at integers: f' = f / 2^s,
  // c' = (c + 0.5) / 2^s - 0.5 (as the loader scales them).
  for (size_t s = 1; s < in.K_scale.size(); ++s) {
    const float f = 1.0f / float(1 << s);
    k_scale_host_.resize(b.intrinsics.size());
    for (size_t i = 0; i < b.intrinsics.size(); i += 4) {
      k_scale_host_[i] = b.intrinsics[i] * f;
      k_scale_host_[i + 1] = b.intrinsics[i + 1] * f;
      k_scale_host_[i + 2] = (b.intrinsics[i + 2] + 0.5f) * f - 0.5f;
      k_scale_host_[i + 3] = (b.intrinsics[i + 3] + 0.5f) * f - 0.5f;
    }
    g_.set_input(in.K_scale[s], k_scale_host_);
  }
}

void StageGraph::run() { g_.run(); }

std::vector<OpProfile> StageGraph::profile() const {
  std::vector<OpProfile> rows = g_.profile();
  std::sort(rows.begin(), rows.end(), [](const OpProfile& a, const OpProfile& b) { return a.ms > b.ms; });
  return rows;
}

std::vector<std::pair<std::string, float>> StageGraph::terms() {
  std::vector<std::pair<std::string, float>> out;
  out.emplace_back("loss", g_.read(total_).at(0));
  for (const auto& [name, t] : terms_) out.emplace_back(name, g_.read(t).at(0));
  return out;
}

}  // namespace epc::train
