#pragma once
// The training losses of EPC composed from the ops of hmp/ (sec. 3.2, eq. 3-6): free functions
// of tensors and the loss config, each tested on its own with finite differences
// (tests/train/test_losses.cpp). The stages that add them up: train/stage_graph.cpp; the
// sources and the deviations from the paper: docs/training.md.
#include <vector>

#include "engine/graph.hpp"
#include "hmp/motion_parser.hpp"
#include "train/config.hpp"

namespace epc::train {

// The loss images of one sample at one resolution (undefined where a stage does not read one).
struct Views {
  Tensor target, prev, next, stereo;  // I_t, I_t-1, I_t+1, the right image of I_t
  // The view MotionNet's source j stands for (sources in time order: t-1, t+1).
  const Tensor& temporal(size_t j) const { return j == 0 ? prev : next; }
};

// Views and intrinsics [N,4] at one view-synthesis scale.
struct ScaleViews {
  Views images;
  Tensor K;
};

// The known stereo transforms [N,4,4], target -> right camera and back; undefined: monocular.
struct StereoPoses {
  Tensor to_stereo, from_stereo;
};

// The hmp stage's moving pixels: the mask S_t of source t+1 and the flow F_t->t+1, both at
// the input size; undefined: every pixel is explained by the rigid motion.
struct MovingPixels {
  Tensor mask, flow;
};

// L_vs (eq. 4, 6): per scale the masked photometric error (L1 + SSIM, beta) of every temporal
// source warped by (D_t, T_t->s) and, with stereo, of the right image warped by the known
// pose and of the target warped into the right view by its own depth; summed over sources,
// averaged over scales. depth_scales [N,2,h_s,w_s] (left, right), poses [N,6] per source.
// scales: the views at each scale (index 0 the input size); with loss.upsample_scales only
// index 0 is read and the depths are upsampled to it. With moving pixels, source t+1 is
// explained per pixel by the rigid motion with weight 1 - S and by the flow with weight S,
// and source t-1 drops the pixels S marks (S held constant there).
Tensor view_synthesis_loss(Graph& g, const std::vector<ScaleViews>& scales, const std::vector<Tensor>& depth_scales,
                           const std::vector<Tensor>& poses, const StereoPoses& stereo, const MovingPixels& moving,
                           const LossConfig& loss);

// L_dne of one depth map [N,1,H,W] (mean-normalised) with the edges E [N,1,H,W]: the weighted
// sum and its three parts.
struct DneLoss {
  Tensor total, depth, normal, edge;
};
DneLoss dne_loss(Graph& g, const Tensor& depth, const Tensor& edges, const Tensor& K, const LossConfig& loss);

// Edge-aware smoothness of the mean-normalised disparity 1 / depth [N,1,H,W] (optional).
Tensor disparity_smoothness_loss(Graph& g, const Tensor& depth, const Tensor& image);

// The flow stage's losses of both directions: the photometric error on visible pixels (V of
// each view from the range map of the opposite flow), the edge-aware smoothness of F / 20,
// and the occluded fraction of the target (logged, not trained).
// With levels (PWC-Net's level 2, 3, ... flows of both directions, in pixels of their level),
// each level is scored the same way against the images halved down to its size, and the
// photometric term is the mean over the full-resolution flow and the levels.
struct FlowLoss {
  Tensor photometric, smoothness, occluded;
};
struct FlowLevels {
  std::vector<Tensor> ts, st;  // index 0 = level 2 (1/4 of the input), then 1/8, ...
};
FlowLoss flow_loss(Graph& g, const Views& views, const Tensor& flow_ts, const Tensor& flow_st, const LossConfig& loss,
                   const FlowLevels& levels = {});

// The rigid flow R = F_rigid(D_t, T_t->t+1) as a target of the flow F_t->t+1 (ours): the masked
// mean of |F - R| / 20 with weight w = clamp((e_F + m - e_R) / 0.02, 0, 1) (no gradient),
// m = loss.flow_rigid_margin, e_R and e_F the eq. 4 errors of I_t+1 warped by R and by F. With
// m = 0.02: 1 where the rigid motion explains I_t at least as well as the flow (the textureless
// road, where the photometric term cannot find the flow), 0 where the flow explains it better
// by 0.02 (a moving car); m < 0 asks the rigid motion to be better by -m. 0 where R leaves the
// image. With loss.flow_rigid_texture = tau > 0, w is also scaled by clamp(1 - t / tau, 0, 1),
// t the mean over RGB of |I_t - I_t halved and upsampled|: the target acts on flat areas. depth_t [N,1,H,W], T [N,4,4], K [N,4]; R, D_t and T get no gradient.
Tensor rigid_flow_distillation(Graph& g, const Tensor& target, const Tensor& next, const Tensor& depth_t,
                               const Tensor& transform, const Tensor& K, const Tensor& flow_ts, const LossConfig& loss);

// The HMP terms (eq. 3) in units of the mean target depth: L_st = mean of |M_b - M| weighted
// by V (1 - S) where the flows agree, L_ms = the edge-aware smoothness of M_d weighted by V S
// there, L_vis = mean of -log(1 - S). depth_t and edges_t [N,1,H,W], S [N,1,H,W].
// With loss.seg > 0 also L_seg: the cross-entropy of S against the residual-flow label
// G = ramp(|F_t->s - F_rigid(D_t, T_t->s)| - seg_threshold) (no gradient into G), on the same
// reliable pixels; transform T_t->s [N,4,4] and K [N,4] then must be given. With
// loss.seg_balance, G's term is weighted 2 (1 - p) and (1 - G)'s 2 p, p = the mean G there (with
// seg_balance_power gamma < 1: 2 (1 - p)^gamma and 2 p^gamma over their sum).
struct HmpLoss {
  Tensor st, ms, vis, seg;
};
// With seg_label rigid_error, target and source (I_t, I_s [N,3,H,W]) must be given too.
HmpLoss hmp_loss(Graph& g, const Tensor& depth_t, const Tensor& edges_t, const hmp::MotionParse& parse,
                 const Tensor& flow_ts, const Tensor& flow_st, const Tensor& mask, const LossConfig& loss,
                 const Tensor& transform = {}, const Tensor& K = {}, const Tensor& target = {},
                 const Tensor& source = {});

// G of L_seg in [0, 1], [N,1,H,W]: 0 below seg_threshold px of residual flow, 1 above 1.5x it,
// linear between. No gradient.
Tensor residual_flow_label(Graph& g, const Tensor& depth_t, const Tensor& transform, const Tensor& K,
                           const Tensor& flow_ts, float threshold);

// G of L_seg from the warps, [N,1,H,W] in [0, 1]: e = the pool x pool box mean (over the pixels
// inside the image) of
// the L1 error e_R of I_t against I_s warped by (D_t, T_t->s), or with flow_ts given of
// e_R - e_F, e_F that of I_s warped by the flow (0 where the rigid warp leaves I_s); 0 below
// threshold, 1 above 1.5x it, linear between. With the camera's length searched
// (model.pose_scale_search) this is where the static-scene explanation fails. No gradient.
Tensor rigid_error_label(Graph& g, const Tensor& target, const Tensor& source, const Tensor& depth_t,
                         const Tensor& transform, const Tensor& K, float threshold, int pool = 3,
                         const Tensor& flow_ts = {});

}  // namespace epc::train
