#include "train/losses.hpp"

#include <algorithm>

#include "engine/error.hpp"
#include "engine/ops/concat.hpp"
#include "engine/ops/elementwise.hpp"
#include "engine/ops/pool.hpp"
#include "engine/ops/reduce.hpp"
#include "engine/ops/resize.hpp"
#include "engine/ops/warp.hpp"
#include "hmp/geometry.hpp"
#include "hmp/losses.hpp"
#include "hmp/normals.hpp"
#include "hmp/photometric.hpp"
#include "hmp/smoothness.hpp"
#include "hmp/visibility.hpp"

namespace epc::train {

using namespace epc::ops;

namespace {

Tensor channel(Graph& g, const Tensor& x, int c) { return slice_channels(g, x, c, 1); }

Tensor resize_to(Graph& g, const Tensor& x, int64_t h, int64_t w) {
  return x.shape()[2] == h && x.shape()[3] == w ? x : resize_bilinear(g, x, h, w);
}

// x / mean(x): the depth regularisers act on mean-normalised depth so that their weights do
// not depend on the scene's scale (monodepth2 normalises disparity the same way).
Tensor mean_normalised(Graph& g, const Tensor& x) { return div(g, x, reshape(g, mean(g, x), Shape{1, 1, 1, 1})); }

Tensor weighted(Graph& g, const Tensor& x, float w) { return w == 1.0f ? x : scale(g, x, w); }

Tensor sum_of(Graph& g, const Tensor& sum, const Tensor& x) { return sum.defined() ? add(g, sum, x) : x; }

}  // namespace

Tensor view_synthesis_loss(Graph& g, const std::vector<ScaleViews>& scales, const std::vector<Tensor>& depth_scales,
                           const std::vector<Tensor>& poses, const StereoPoses& stereo, const MovingPixels& moving,
                           const LossConfig& loss) {
  const int64_t h = scales.at(0).images.target.shape()[2], w = scales.at(0).images.target.shape()[3];
  const float beta = loss.beta;
  const bool upsample = loss.upsample_scales;
  std::vector<Tensor> T;
  for (const Tensor& p : poses) T.push_back(hmp::pose_vec2mat(g, p));
  Tensor sum;
  auto rigid_error = [&](const Tensor& target, const Tensor& source, const Tensor& depth, const Tensor& transform,
                         const Tensor& K, Tensor* valid) {
    return hmp::photometric_map(g, target, hmp::inverse_warp(g, source, depth, transform, K, valid), beta);
  };
  const int count = std::min<int>(loss.scales, int(depth_scales.size()));
  for (int s = 0; s < count; ++s) {
    const Tensor d = depth_scales[size_t(s)];  // [N,2,h_s,w_s]: left (target) and right view
    const ScaleViews& at = scales.at(upsample ? 0 : size_t(s));
    const Views& im = at.images;
    auto resolution = [&](const Tensor& x) { return upsample ? resize_to(g, x, h, w) : x; };
    const Tensor dt = resolution(channel(g, d, 0));
    Tensor S, flow_error;
    if (moving.mask.defined()) {
      const int64_t hs = im.target.shape()[2], ws = im.target.shape()[3];
      S = resize_to(g, moving.mask, hs, ws);
      const Tensor f = scale(g, resize_to(g, moving.flow, hs, ws), float(ws) / float(w));
      flow_error = hmp::photometric_map(g, im.target, flow_warp(g, im.next, f), beta);
    }
    // loss.min_reprojection (not where S is in use): per pixel the best-explaining source in
    // view (an out-of-view sample's error raised by kOutOfView, more than eq. 4 can reach), over
    // the pixels some source sees, weighted as the sum of the per-source means it replaces.
    const bool per_pixel_min = loss.min_reprojection && !S.defined() && T.size() > 1;
    constexpr float kOutOfView = 16.0f;
    Tensor best, seen;
    for (size_t j = 0; j < T.size(); ++j) {
      Tensor valid;
      Tensor error = rigid_error(im.target, im.temporal(j), dt, T[j], at.K, &valid);
      if (per_pixel_min) {
        const Tensor e = add(g, error, affine(g, valid, -kOutOfView, kOutOfView));
        best = best.defined() ? minimum(g, best, e) : e;
        seen = seen.defined() ? maximum(g, seen, valid) : valid;
        continue;
      }
      if (S.defined())
        error = j == 1 ? add(g, mul(g, affine(g, S, -1.0f, 1.0f), error), mul(g, S, flow_error))
                       : mul(g, affine(g, stop_gradient(g, S), -1.0f, 1.0f), error);
      sum = sum_of(g, sum, hmp::masked_mean(g, error, valid));
    }
    if (per_pixel_min) sum = sum_of(g, sum, scale(g, hmp::masked_mean(g, best, seen), float(T.size())));
    if (stereo.to_stereo.defined()) {
      Tensor valid;
      Tensor error = rigid_error(im.target, im.stereo, dt, stereo.to_stereo, at.K, &valid);
      sum = sum_of(g, sum, hmp::masked_mean(g, error, valid));
      // The other direction of the stereo pair: the right view's depth (channel 1) synthesises
      // the right image from the target with the known inverse pose.
      error = rigid_error(im.stereo, im.target, resolution(channel(g, d, 1)), stereo.from_stereo, at.K, &valid);
      sum = sum_of(g, sum, hmp::masked_mean(g, error, valid));
    }
  }
  return scale(g, sum, 1.0f / float(count));
}

DneLoss dne_loss(Graph& g, const Tensor& depth, const Tensor& edges, const Tensor& K, const LossConfig& loss) {
  const hmp::DneTerms t = hmp::dne_losses(g, mean_normalised(g, depth), K, edges, loss.edge_alpha);
  DneLoss out{Tensor(), t.depth, t.normal, t.edge};
  out.total = add(g, weighted(g, t.depth, loss.dne_depth), weighted(g, t.normal, loss.dne_normal));
  out.total = add(g, out.total, weighted(g, t.edge, loss.dne_edge));
  return out;
}

Tensor disparity_smoothness_loss(Graph& g, const Tensor& depth, const Tensor& image) {
  return hmp::smoothness(g, mean_normalised(g, reciprocal(g, depth)), image, 1);
}

FlowLoss flow_loss(Graph& g, const Views& v, const Tensor& flow_ts, const Tensor& flow_st, const LossConfig& loss,
                   const FlowLevels& levels) {
  const float beta = loss.beta;
  // Both directions at one resolution; visibility of view t's pixels in s from the range map of
  // F_s->t (Wang et al. 2018).
  auto photometric = [&](const Tensor& a, const Tensor& b, const Tensor& f_ab, const Tensor& f_ba, Tensor* v_a) {
    const Tensor vis_a = hmp::visibility(g, f_ba), vis_b = hmp::visibility(g, f_ab);
    if (v_a) *v_a = vis_a;
    const Tensor l_a = hmp::masked_mean(g, hmp::photometric_map(g, a, flow_warp(g, b, f_ab), beta), vis_a);
    const Tensor l_b = hmp::masked_mean(g, hmp::photometric_map(g, b, flow_warp(g, a, f_ba), beta), vis_b);
    return add(g, l_a, l_b);
  };
  FlowLoss out;
  Tensor v_t;
  out.photometric = photometric(v.target, v.next, flow_ts, flow_st, &v_t);
  if (levels.ts.size() != levels.st.size()) throw Error("flow_loss: levels of both directions differ in number");
  if (!levels.ts.empty()) {
    // Halving is an exact 2x2 box filter with bilinear sampling at pixel centres.
    Tensor a = v.target, b = v.next, sum = out.photometric;
    for (size_t l = 0; l < levels.ts.size(); ++l) {
      const int64_t hl = levels.ts[l].shape()[2];
      while (a.shape()[2] > hl) {
        a = resize_bilinear(g, a, a.shape()[2] / 2, a.shape()[3] / 2);
        b = resize_bilinear(g, b, b.shape()[2] / 2, b.shape()[3] / 2);
      }
      sum = add(g, sum, photometric(a, b, levels.ts[l], levels.st[l], nullptr));
    }
    out.photometric = scale(g, sum, 1.0f / float(levels.ts.size() + 1));
  }
  const int order = loss.flow_smoothness_order;
  out.smoothness = add(g, hmp::smoothness(g, scale(g, flow_ts, 1.0f / 20.0f), v.target, order),
                       hmp::smoothness(g, scale(g, flow_st, 1.0f / 20.0f), v.next, order));
  out.occluded = affine(g, mean(g, v_t), -1.0f, 1.0f);
  return out;
}

Tensor rigid_flow_distillation(Graph& g, const Tensor& target, const Tensor& next, const Tensor& depth_t,
                               const Tensor& transform, const Tensor& K, const Tensor& flow_ts, const LossConfig& loss) {
  const Tensor D = stop_gradient(g, depth_t), T = stop_gradient(g, transform);
  const Tensor rigid = hmp::rigid_flow(g, D, T, K);
  Tensor valid;
  const Tensor e_rigid = hmp::photometric_map(g, target, hmp::inverse_warp(g, next, D, T, K, &valid), loss.beta);
  const Tensor e_flow = hmp::photometric_map(g, target, flow_warp(g, next, stop_gradient(g, flow_ts)), loss.beta);
  constexpr float kRamp = 0.02f;
  const Tensor w = mul(
      g, clamp(g, affine(g, sub(g, e_flow, e_rigid), 1.0f / kRamp, loss.flow_rigid_margin / kRamp), 0.0f, 1.0f), valid);
  Tensor weight = w;
  if (loss.flow_rigid_texture > 0) {
    // Texture t: |I_t - I_t halved and upsampled again|, the mean over RGB.
    const int64_t h = target.shape()[2], wd = target.shape()[3];
    const Tensor d = abs(g, sub(g, target, resize_bilinear(g, resize_bilinear(g, target, h / 2, wd / 2), h, wd)));
    const Tensor t = scale(g, add(g, add(g, channel(g, d, 0), channel(g, d, 1)), channel(g, d, 2)), 1.0f / 3.0f);
    weight = mul(g, weight, clamp(g, affine(g, t, -1.0f / loss.flow_rigid_texture, 1.0f), 0.0f, 1.0f));
  }
  return hmp::masked_mean(g, abs(g, scale(g, sub(g, flow_ts, rigid), 1.0f / 20.0f)), stop_gradient(g, weight));
}

Tensor residual_flow_label(Graph& g, const Tensor& depth_t, const Tensor& transform, const Tensor& K,
                           const Tensor& flow_ts, float threshold) {
  const Tensor rigid = hmp::rigid_flow(g, stop_gradient(g, depth_t), stop_gradient(g, transform), K);
  const Tensor d = sub(g, stop_gradient(g, flow_ts), rigid);
  const Tensor r = sqrt(g, add(g, square(g, channel(g, d, 0)), square(g, channel(g, d, 1))));
  return clamp(g, affine(g, r, 2.0f / threshold, -2.0f), 0.0f, 1.0f);
}

Tensor rigid_error_label(Graph& g, const Tensor& target, const Tensor& source, const Tensor& depth_t,
                         const Tensor& transform, const Tensor& K, float threshold, int pool, const Tensor& flow_ts) {
  if (pool < 1 || pool % 2 == 0) throw Error("rigid_error_label: the pool size must be odd, not " + std::to_string(pool));
  const Tensor it = stop_gradient(g, target), is = stop_gradient(g, source);
  Tensor valid;
  const Tensor rigid = hmp::inverse_warp(g, is, stop_gradient(g, depth_t), stop_gradient(g, transform), K, &valid);
  Tensor e = hmp::photometric_map(g, it, rigid, 0.0f);
  // Where the flow leaves I_s its warp reads zeros, so e_R - e_F < 0 there and adds no evidence.
  // (The flow warp's validity mask is not applied: this is the form the runs of
  // docs/experiments.md measured.)
  if (flow_ts.defined())
    e = mul(g, sub(g, e, hmp::photometric_map(g, it, flow_warp(g, is, stop_gradient(g, flow_ts)), 0.0f)), valid);
  if (pool > 1) e = avg_pool2d(g, e, pool, 1, pool / 2);
  return clamp(g, affine(g, e, 2.0f / threshold, -2.0f), 0.0f, 1.0f);
}

HmpLoss hmp_loss(Graph& g, const Tensor& depth_t, const Tensor& edges_t, const hmp::MotionParse& p,
                 const Tensor& flow_ts, const Tensor& flow_st, const Tensor& S, const LossConfig& loss,
                 const Tensor& transform, const Tensor& K, const Tensor& target, const Tensor& source) {
  const Tensor one_minus_S = affine(g, S, -1.0f, 1.0f);
  // In units of the mean target depth: in metres a depth network lowers the 3-D terms by
  // shrinking the whole scene (docs/hmp.md, "scale").
  const Tensor unit = reshape(g, reciprocal(g, mean(g, depth_t)), Shape{1, 1, 1, 1});
  const Tensor background = mul(g, p.background, unit), scene = mul(g, p.scene_flow, unit);
  // L_st: V (1 - S) |M_b - M^_b|, M^_b = V (1 - S) M (eq. 3), the mean over x, y, z and pixels
  // (x3, the per-pixel L1 norm, was measured worse on moving objects: docs/experiments.md).
  // Only where the flows agree (forward-backward consistent, docs/training.md): a weak flow's
  // wrong correspondences would pull the depths instead.
  const Tensor reliable = mul(g, p.visibility, hmp::flow_consistency(g, flow_ts, flow_st));
  const Tensor st_weight = mul(g, reliable, one_minus_S);
  HmpLoss out;
  out.st = mean(g, mul(g, abs(g, sub(g, background, scene)), st_weight));
  // L_ms on M_d = V S (M - M_b) (eq. 1's object motion), kappa from the edges of I_t.
  const Tensor kappa = hmp::edge_affinity(g, edges_t, loss.edge_alpha);
  out.ms = mean(g, hmp::motion_smoothness(g, mul(g, p.object, unit), kappa, mul(g, reliable, S)));
  out.vis = mean(g, hmp::neg_log_one_minus(g, S));
  if (loss.seg > 0) {
    if (!transform.defined() || !K.defined() || (loss.seg_label != "residual_flow" && !(target.defined() && source.defined())))
      throw Error("hmp_loss: loss.seg with label " + loss.seg_label + " needs T, K" +
                  (loss.seg_label == "residual_flow" ? "" : " and the images I_t, I_s"));
    const Tensor G =
        loss.seg_label == "residual_flow"
            ? residual_flow_label(g, depth_t, transform, K, flow_ts, loss.seg_threshold)
            : rigid_error_label(g, target, source, depth_t, transform, K, loss.seg_error_threshold, loss.seg_pool,
                                loss.seg_label == "rigid_minus_flow" ? flow_ts : Tensor{});
    const Tensor weight = stop_gradient(g, reliable);
    Tensor pos = G, neg = affine(g, G, -1.0f, 1.0f);
    if (loss.seg_balance) {
      // HED's balance: with p the mean label, positives 2 (1 - p), negatives 2 p, so both classes
      // weigh the same and a balanced batch (p = 1/2) keeps the plain cross-entropy.
      const Tensor p_mean = reshape(g, hmp::masked_mean(g, G, weight), Shape{1, 1, 1, 1});
      const float gamma = loss.seg_balance_power;
      if (gamma == 1.0f) {
        pos = mul(g, pos, affine(g, p_mean, -2.0f, 2.0f));
        neg = mul(g, neg, scale(g, p_mean, 2.0f));
      } else {
        // (1 - p)^gamma and p^gamma over half their sum: gamma < 1 weighs the rare class less
        // than HED does, so S passes 0.5 only where the label is further above its mean.
        // v^gamma, exactly 0 at v = 0 (where log is undefined), so that a batch of one class
        // still gets no L_seg.
        auto power = [&](const Tensor& v) {
          return mul(g, exp(g, scale(g, log(g, clamp(g, v, 1e-30f, 1.0f)), gamma)),
                     clamp(g, scale(g, v, 1e30f), 0.0f, 1.0f));
        };
        const Tensor a = power(affine(g, p_mean, -1.0f, 1.0f)), b = power(p_mean);
        const Tensor norm = reciprocal(g, scale(g, add(g, a, b), 0.5f));
        pos = mul(g, pos, mul(g, a, norm));
        neg = mul(g, neg, mul(g, b, norm));
      }
    }
    // -G log S - (1 - G) log(1 - S), -log S written as -log(1 - (1 - S)).
    const Tensor bce =
        add(g, mul(g, pos, hmp::neg_log_one_minus(g, one_minus_S)), mul(g, neg, hmp::neg_log_one_minus(g, S)));
    out.seg = mean(g, mul(g, bce, weight));
  }
  return out;
}

}  // namespace epc::train
