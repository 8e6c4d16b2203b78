// The training losses of train/losses.hpp on small inputs: gradients against central
// differences of the device functions themselves, and the moving-pixel blend's gradient for
// the mask S written out by hand.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "engine/ops/concat.hpp"
#include "engine/ops/elementwise.hpp"
#include "engine/ops/resize.hpp"
#include "engine/ops/warp.hpp"
#include "hmp/geometry.hpp"
#include "hmp/motion_parser.hpp"
#include "hmp/photometric.hpp"
#include "hmp/visibility.hpp"
#include "tests/support/op_harness.hpp"
#include "train/losses.hpp"

namespace epc::train {
namespace {

using test::HostTensor;

constexpr int64_t kH = 8, kW = 16;

// Smooth images: the photometric terms then change smoothly with the warps.
HostTensor smooth_image(int64_t h, int64_t w, float phase) {
  HostTensor t{Shape{1, 3, h, w}, {}};
  for (int64_t c = 0; c < 3; ++c)
    for (int64_t y = 0; y < h; ++y)
      for (int64_t x = 0; x < w; ++x) {
        const double u = double(x) * 16.0 / double(w), v = double(y) * 8.0 / double(h);
        t.data.push_back(float(0.5 + 0.3 * std::sin(0.6 * u + 1.1 * double(c) + phase) * std::cos(0.5 * v - phase)));
      }
  return t;
}

HostTensor filled(const Shape& s, float lo, float hi, uint32_t seed) { return test::random_tensor(s, seed, lo, hi); }

HostTensor intrinsics(int64_t h, int64_t w) {
  return {Shape{1, 4}, {float(w) * 0.5f, float(w) * 0.5f, float(w) * 0.5f - 0.5f, float(h) * 0.5f - 0.5f}};
}

// A pure translation [1,4,4].
HostTensor translation(float tx, float ty) {
  HostTensor t{Shape{1, 4, 4}, std::vector<float>(16, 0.0f)};
  for (int k = 0; k < 4; ++k) t.data[size_t(k) * 5] = 1.0f;
  t.data[3] = tx;
  t.data[7] = ty;
  return t;
}

// Camera motions that move every pixel by 0.2-0.8 px in x and y at depths 3-4 (fx = fy = 8):
// no pixel's sample sits on the border of the valid region, whose indicator is a step (a
// central difference across it is no derivative). Rotations stay small.
HostTensor pose(float tx, float ty, uint32_t seed) {
  HostTensor p = filled(Shape{1, 6}, -0.002f, 0.002f, seed);
  p.data[0] = tx;
  p.data[1] = ty;
  return p;
}

// Inputs of view_synthesis_loss at two scales, with stereo and the moving-pixel blend.
enum VsInput {
  kDepth0, kDepth1, kPosePrev, kPoseNext, kMask, kFlow,
  kTarget0, kPrev0, kNext0, kStereo0, kTarget1, kPrev1, kNext1, kStereo1, kK0, kK1, kToStereo, kFromStereo,
  kVsInputs
};

std::vector<HostTensor> vs_inputs() {
  std::vector<HostTensor> in(kVsInputs);
  in[kDepth0] = filled(Shape{1, 2, kH, kW}, 3.0f, 4.0f, 1);
  in[kDepth1] = filled(Shape{1, 2, kH / 2, kW / 2}, 3.0f, 4.0f, 2);
  in[kPosePrev] = pose(-0.2f, -0.1f, 3);
  in[kPoseNext] = pose(0.2f, 0.1f, 4);
  in[kMask] = filled(Shape{1, 1, kH, kW}, 0.2f, 0.8f, 5);
  in[kFlow] = filled(Shape{1, 2, kH, kW}, -0.8f, 0.8f, 6);
  const float phases[4] = {0.0f, 0.3f, -0.25f, 0.5f};
  for (int i = 0; i < 4; ++i) {
    in[size_t(kTarget0 + i)] = smooth_image(kH, kW, phases[i]);
    in[size_t(kTarget1 + i)] = smooth_image(kH / 2, kW / 2, phases[i]);
  }
  in[kK0] = intrinsics(kH, kW);
  in[kK1] = intrinsics(kH / 2, kW / 2);
  in[kToStereo] = translation(-0.3f, 0.1f);
  in[kFromStereo] = translation(0.3f, -0.1f);
  return in;
}

Tensor view_synthesis(Graph& g, const std::vector<Tensor>& in, int scales, bool moving, bool min_reprojection = false) {
  LossConfig l;
  l.scales = scales;
  l.min_reprojection = min_reprojection;
  const std::vector<ScaleViews> views = {
      {{in[kTarget0], in[kPrev0], in[kNext0], in[kStereo0]}, in[kK0]},
      {{in[kTarget1], in[kPrev1], in[kNext1], in[kStereo1]}, in[kK1]}};
  const MovingPixels m = moving ? MovingPixels{in[kMask], in[kFlow]} : MovingPixels{};
  return view_synthesis_loss(g, views, {in[kDepth0], in[kDepth1]}, {in[kPosePrev], in[kPoseNext]},
                             {in[kToStereo], in[kFromStereo]}, m, l);
}

std::vector<bool> marks(size_t n, std::initializer_list<int> which) {
  std::vector<bool> m(n, false);
  for (int i : which) m[size_t(i)] = true;
  return m;
}

TEST(Losses, ViewSynthesisGradientsMatchCentralDifferences) {
  const auto in = vs_inputs();
  std::vector<double> h(kVsInputs, 1e-3);
  h[kPosePrev] = h[kPoseNext] = 1e-4;
  for (bool moving : {false, true}) {
    SCOPED_TRACE(moving ? "moving pixels" : "rigid");
    // Not S: source t-1 reads it through a stop-gradient, which a difference sees (the next
    // test pins its gradient exactly).
    const std::vector<bool> check =
        moving ? marks(kVsInputs, {kDepth0, kDepth1, kPosePrev, kPoseNext, kFlow, kTarget0})
               : marks(kVsInputs, {kDepth0, kDepth1, kPosePrev, kPoseNext, kStereo0});
    test::expect_directional_gradients(
        in, [&](Graph& g, const std::vector<Tensor>& t) { return view_synthesis(g, t, 2, moving); }, check, h, 5e-2,
        0.0, "view_synthesis_loss");
  }
}

TEST(Losses, MinReprojectionGradientsMatchCentralDifferences) {
  const auto in = vs_inputs();
  std::vector<double> h(kVsInputs, 1e-3);
  h[kPosePrev] = h[kPoseNext] = 1e-4;
  test::expect_directional_gradients(
      in, [&](Graph& g, const std::vector<Tensor>& t) { return view_synthesis(g, t, 2, false, true); },
      marks(kVsInputs, {kDepth0, kDepth1, kPosePrev, kPoseNext, kPrev0, kNext0}), h, 5e-2, 0.0,
      "view_synthesis_loss (min_reprojection)");
}

// Monocular, one scale: L = 2 sum_p seen(p) min_j e'_j(p) / sum_p seen(p), e'_j = e_j + 16 (1 -
// V_j) and seen = max_j V_j, from each source's error and validity by the same ops. The
// motions move every pixel by 1.0-1.3 px, so the columns at the borders are out of one source's
// view and in the other's.
TEST(Losses, MinReprojectionTakesTheBestSourceInViewPerPixel) {
  auto in = vs_inputs();
  in[kPosePrev] = pose(-0.5f, 0.0f, 3);
  in[kPoseNext] = pose(0.5f, 0.0f, 4);
  const auto loss = [](Graph& g, const std::vector<Tensor>& t) {
    LossConfig l;
    l.scales = 1;
    l.min_reprojection = true;
    return view_synthesis_loss(g, {{{t[kTarget0], t[kPrev0], t[kNext0], t[kStereo0]}, t[kK0]}}, {t[kDepth0]},
                               {t[kPosePrev], t[kPoseNext]}, {}, {}, l);
  };
  const test::OpResult r = test::run_op(in, loss);
  const test::OpResult parts = test::run_op(in, [&](Graph& g, const std::vector<Tensor>& t) {
    const Tensor d = ops::slice_channels(g, t[kDepth0], 0, 1);
    std::vector<Tensor> maps;
    for (int j : {kPosePrev, kPoseNext}) {
      Tensor valid;
      const Tensor source = t[j == kPosePrev ? kPrev0 : kNext0];
      maps.push_back(hmp::photometric_map(
          g, t[kTarget0], hmp::inverse_warp(g, source, d, hmp::pose_vec2mat(g, t[size_t(j)]), t[kK0], &valid), 0.5f));
      maps.push_back(valid);
    }
    return ops::concat_channels(g, maps);  // e_prev, V_prev, e_next, V_next
  });
  const size_t n = size_t(kH * kW);
  const float* o = parts.output.data();
  double num = 0, den = 0;
  int one_source = 0, from_prev = 0, from_next = 0;
  for (size_t p = 0; p < n; ++p) {
    const double e0 = o[p] + 16.0 * (1.0 - o[n + p]), e1 = o[2 * n + p] + 16.0 * (1.0 - o[3 * n + p]);
    const double seen = std::max(o[n + p], o[3 * n + p]);
    one_source += o[n + p] != o[3 * n + p];
    if (o[n + p] > 0 && o[3 * n + p] > 0) (e0 < e1 ? from_prev : from_next) += 1;
    num += seen * std::min(e0, e1);
    den += seen;
  }
  EXPECT_GE(one_source, 2 * kH) << "the border columns are out of one source's view";
  EXPECT_GT(from_prev, 10);
  EXPECT_GT(from_next, 10);
  ASSERT_EQ(r.output.size(), 1u);
  EXPECT_NEAR(r.output[0], 2.0 * num / den, 1e-5 * 2.0 * num / den);
}

// With the blend, source t+1's error is (1 - S) e_rigid + S e_flow and source t-1's drops the
// pixels S marks with S held constant: dL/dS = V (e_flow - e_rigid) / sum(V) at one scale.
TEST(Losses, MaskGetsItsGradientFromFlowErrorMinusRigidError) {
  const auto in = vs_inputs();
  const std::vector<float> dy{1.0f};
  const test::OpResult r = test::run_op(
      in, [&](Graph& g, const std::vector<Tensor>& t) { return view_synthesis(g, t, 1, true); }, &dy,
      marks(kVsInputs, {kMask}));
  // e_rigid, e_flow and V of source t+1, by the same ops, concatenated as [3,H,W].
  const test::OpResult parts = test::run_op(in, [&](Graph& g, const std::vector<Tensor>& t) {
    Tensor valid;
    const Tensor d = ops::slice_channels(g, t[kDepth0], 0, 1);
    const Tensor rigid = hmp::photometric_map(
        g, t[kTarget0], hmp::inverse_warp(g, t[kNext0], d, hmp::pose_vec2mat(g, t[kPoseNext]), t[kK0], &valid), 0.5f);
    const Tensor flow = hmp::photometric_map(g, t[kTarget0], ops::flow_warp(g, t[kNext0], t[kFlow]), 0.5f);
    return ops::concat_channels(g, {rigid, flow, valid});
  });
  const size_t n = size_t(kH * kW);
  double valid_sum = 0;
  for (size_t p = 0; p < n; ++p) valid_sum += parts.output[2 * n + p];
  ASSERT_GT(valid_sum, 0.5 * double(n));
  std::vector<double> expected(n);
  for (size_t p = 0; p < n; ++p)
    expected[p] = double(parts.output[2 * n + p]) * (double(parts.output[n + p]) - double(parts.output[p])) / valid_sum;
  test::expect_close(r.grads[kMask], expected, 1e-7, 1e-4, "dL_vs/dS");
}

TEST(Losses, DneGradientsMatchCentralDifferences) {
  const std::vector<HostTensor> in = {filled(Shape{1, 1, kH, kW}, 2.0f, 4.0f, 11), filled(Shape{1, 1, kH, kW}, 0.0f, 0.3f, 12),
                                      intrinsics(kH, kW)};
  test::expect_directional_gradients(
      in, [](Graph& g, const std::vector<Tensor>& t) { return dne_loss(g, t[0], t[1], t[2], LossConfig{}).total; },
      {true, true, false}, {1e-3, 1e-4, 0.0}, 5e-2, 0.0, "dne_loss");
}

// V comes from the range maps of the flows and carries no gradient by design, so the check is
// on the images (the flows' gradients are the warp and smoothness ops' own tests).
TEST(Losses, FlowLossGradientsMatchCentralDifferences) {
  const std::vector<HostTensor> in = {smooth_image(kH, kW, 0.0f), smooth_image(kH, kW, 0.4f),
                                      filled(Shape{1, 2, kH, kW}, -0.8f, 0.8f, 21), filled(Shape{1, 2, kH, kW}, -0.8f, 0.8f, 22)};
  test::expect_directional_gradients(
      in,
      [](Graph& g, const std::vector<Tensor>& t) {
        const FlowLoss f = flow_loss(g, Views{t[0], Tensor(), t[1], Tensor()}, t[2], t[3], LossConfig{});
        return ops::add(g, f.photometric, ops::scale(g, f.smoothness, 0.5f));
      },
      {true, true, false, false}, {1e-3, 1e-3, 0.0, 0.0}, 5e-2, 0.0, "flow_loss");
}

// With PWC-Net's levels, the photometric term is the mean of the full-resolution one and each
// level's, the images halved to the level's size; the gradients for the images follow.
TEST(Losses, FlowLossAveragesTheLevelsAtTheirOwnResolution) {
  const std::vector<HostTensor> in = {smooth_image(kH, kW, 0.0f), smooth_image(kH, kW, 0.4f),
                                      filled(Shape{1, 2, kH, kW}, -0.8f, 0.8f, 21), filled(Shape{1, 2, kH, kW}, -0.8f, 0.8f, 22),
                                      filled(Shape{1, 2, kH / 2, kW / 2}, -0.4f, 0.4f, 23), filled(Shape{1, 2, kH / 2, kW / 2}, -0.4f, 0.4f, 24),
                                      filled(Shape{1, 2, kH / 4, kW / 4}, -0.2f, 0.2f, 25), filled(Shape{1, 2, kH / 4, kW / 4}, -0.2f, 0.2f, 26)};
  auto with_levels = [](Graph& g, const std::vector<Tensor>& t) {
    return flow_loss(g, Views{t[0], Tensor(), t[1], Tensor()}, t[2], t[3], LossConfig{}, {{t[4], t[6]}, {t[5], t[7]}})
        .photometric;
  };
  const test::OpResult r = test::run_op(in, with_levels);
  const test::OpResult parts = test::run_op(in, [](Graph& g, const std::vector<Tensor>& t) {
    Tensor a = t[0], b = t[1];
    std::vector<Tensor> terms{flow_loss(g, Views{a, Tensor(), b, Tensor()}, t[2], t[3], LossConfig{}).photometric};
    for (int l = 0; l < 2; ++l) {
      a = ops::resize_bilinear(g, a, a.shape()[2] / 2, a.shape()[3] / 2);
      b = ops::resize_bilinear(g, b, b.shape()[2] / 2, b.shape()[3] / 2);
      terms.push_back(flow_loss(g, Views{a, Tensor(), b, Tensor()}, t[size_t(4 + 2 * l)], t[size_t(5 + 2 * l)], LossConfig{}).photometric);
    }
    return ops::concat_channels(g, {ops::reshape(g, terms[0], Shape{1, 1, 1, 1}), ops::reshape(g, terms[1], Shape{1, 1, 1, 1}),
                                    ops::reshape(g, terms[2], Shape{1, 1, 1, 1})});
  });
  const double expected = (double(parts.output[0]) + double(parts.output[1]) + double(parts.output[2])) / 3.0;
  EXPECT_GT(std::abs(double(parts.output[1]) - double(parts.output[0])), 1e-4);  // the levels do differ
  test::expect_close(r.output, {expected}, 1e-6, 1e-5, "photometric over levels");
  test::expect_directional_gradients(in, with_levels, {true, true, false, false, false, false, false, false},
                                     std::vector<double>(8, 1e-3), 5e-2, 0.0, "flow_loss levels");
}

// Every HMP term through the motion parse, weighted 1 / 2 / 3 so that a wrong sign or a lost
// term shows. The flows (V and the consistency weight carry no gradient) stay fixed.
TEST(Losses, HmpGradientsMatchCentralDifferences) {
  enum { kDt, kDs, kFts, kFst, kPose, kK, kEdges, kS, kCount };
  std::vector<HostTensor> in(kCount);
  in[kDt] = filled(Shape{1, 1, kH, kW}, 3.0f, 4.0f, 31);
  in[kDs] = filled(Shape{1, 1, kH, kW}, 3.0f, 4.0f, 32);
  in[kFts] = filled(Shape{1, 2, kH, kW}, -0.6f, 0.6f, 33);
  in[kFst] = in[kFts];
  for (float& v : in[kFst].data) v = -v;  // consistent flows: the terms see most pixels
  in[kPose] = pose(0.2f, 0.1f, 34);
  in[kK] = intrinsics(kH, kW);
  in[kEdges] = filled(Shape{1, 1, kH, kW}, 0.0f, 0.3f, 35);
  in[kS] = filled(Shape{1, 1, kH, kW}, 0.2f, 0.8f, 36);
  std::vector<double> h(kCount, 1e-3);
  h[kPose] = h[kEdges] = 1e-4;
  test::expect_directional_gradients(
      in,
      [&](Graph& g, const std::vector<Tensor>& t) {
        const hmp::MotionParse p =
            hmp::parse_motion(g, t[kDt], t[kDs], t[kFts], t[kFst], hmp::pose_vec2mat(g, t[kPose]), t[kK]);
        const HmpLoss l = hmp_loss(g, t[kDt], t[kEdges], p, t[kFts], t[kFst], t[kS], LossConfig{});
        return ops::add(g, ops::add(g, l.st, ops::scale(g, l.ms, 2.0f)), ops::scale(g, l.vis, 3.0f));
      },
      marks(kCount, {kDt, kDs, kPose, kEdges, kS}), h, 5e-2, 0.0, "hmp_loss");
}

// G = clamp(2 r / tau - 2, 0, 1), r = |F - F_rigid|. With a pure translation t and a constant
// depth d the rigid flow is exactly (fx t_x / d, fy t_y / d); the flow below adds 0..2 tau.
TEST(Losses, ResidualFlowLabelRampsFromThresholdToOneAndAHalf) {
  constexpr float kTau = 0.8f, kDepth = 4.0f;
  const HostTensor K = intrinsics(kH, kW);  // fx = fy = 8
  HostTensor p{Shape{1, 6}, {0.2f, -0.1f, 0.0f, 0.0f, 0.0f, 0.0f}};
  HostTensor depth{Shape{1, 1, kH, kW}, std::vector<float>(size_t(kH * kW), kDepth)};
  HostTensor flow{Shape{1, 2, kH, kW}, {}};
  const size_t n = size_t(kH * kW);
  flow.data.resize(2 * n);
  std::vector<double> expected(n);
  for (size_t i = 0; i < n; ++i) {
    const double r = 2.0 * kTau * double(i) / double(n - 1);  // the residual, along x
    flow.data[i] = float(8.0 * 0.2 / kDepth + r);
    flow.data[n + i] = float(8.0 * -0.1 / kDepth);
    expected[i] = std::clamp(2.0 * r / kTau - 2.0, 0.0, 1.0);
  }
  const test::OpResult r = test::run_op({depth, p, K, flow}, [&](Graph& g, const std::vector<Tensor>& t) {
    return residual_flow_label(g, t[0], hmp::pose_vec2mat(g, t[1]), t[2], t[3], kTau);
  });
  test::expect_close(r.output, expected, 2e-4, 0.0, "G");
}

// G = clamp(2 e / tau - 2, 0, 1), e the 3x3 mean of the rigid warp's L1 error. With no motion
// the warp is I_s itself, so a source brighter than the target by c(x) = 0..2 tau along x
// (linear, so its 3x3 mean is itself away from the border) gives e = c.
TEST(Losses, RigidErrorLabelRampsFromThresholdToOneAndAHalf) {
  constexpr float kTau = 0.04f;
  const HostTensor K = intrinsics(kH, kW);
  const HostTensor p{Shape{1, 6}, std::vector<float>(6, 0.0f)};
  const HostTensor depth{Shape{1, 1, kH, kW}, std::vector<float>(size_t(kH * kW), 4.0f)};
  const HostTensor target = smooth_image(kH, kW, 0.0f);
  HostTensor source = target;
  auto offset = [&](int64_t x) { return 2.0 * kTau * double(x) / double(kW - 1); };
  for (int64_t c = 0; c < 3; ++c)
    for (int64_t y = 0; y < kH; ++y)
      for (int64_t x = 0; x < kW; ++x) source.data[size_t((c * kH + y) * kW + x)] += float(offset(x));
  const test::OpResult r = test::run_op({target, source, depth, p, K}, [&](Graph& g, const std::vector<Tensor>& t) {
    return rigid_error_label(g, t[0], t[1], t[2], hmp::pose_vec2mat(g, t[3]), t[4], kTau);
  });
  ASSERT_EQ(r.shape, (Shape{1, 1, kH, kW}));
  std::vector<float> inner;
  std::vector<double> expected;
  for (int64_t y = 1; y + 1 < kH; ++y)
    for (int64_t x = 1; x + 1 < kW; ++x) {
      inner.push_back(r.output[size_t(y * kW + x)]);
      expected.push_back(std::clamp(2.0 * offset(x) / kTau - 2.0, 0.0, 1.0));
    }
  test::expect_close(inner, expected, 2e-4, 0.0, "G");
}

// rigid_minus_flow: e = e_R - e_F. A source that is the target shifted right by one pixel, the
// flow (1, 0) that explains it and no camera motion: e_F = 0 and e_R = the image's slope a per
// pixel (linear along x), so G = clamp(2 a / tau - 2, 0, 1) where the 3x3 box stays off the
// last column (there the flow leaves the image, its warp reads 0 and e < 0); a constant brightness offset
// that neither warp explains gives e_R = e_F and G = 0.
TEST(Losses, RigidMinusFlowLabelSeesWhatOnlyTheFlowExplains) {
  constexpr float kTau = 0.03f, kSlope = 0.04f;
  const HostTensor K = intrinsics(kH, kW);
  const HostTensor p{Shape{1, 6}, std::vector<float>(6, 0.0f)};
  const HostTensor depth{Shape{1, 1, kH, kW}, std::vector<float>(size_t(kH * kW), 4.0f)};
  HostTensor target{Shape{1, 3, kH, kW}, {}}, shifted = target, brighter = target;
  for (int64_t c = 0; c < 3; ++c)
    for (int64_t y = 0; y < kH; ++y)
      for (int64_t x = 0; x < kW; ++x) {
        const float v = 0.2f + 0.01f * float(c) + kSlope * float(x);
        target.data.push_back(v);
        shifted.data.push_back(v - kSlope);  // I_s(x) = I_t(x - 1)
        brighter.data.push_back(v + 0.1f);
      }
  HostTensor flow{Shape{1, 2, kH, kW}, std::vector<float>(size_t(2 * kH * kW), 0.0f)};
  for (int64_t i = 0; i < kH * kW; ++i) flow.data[size_t(i)] = 1.0f;
  auto label = [&](Graph& g, const std::vector<Tensor>& t) {
    return rigid_error_label(g, t[0], t[1], t[2], hmp::pose_vec2mat(g, t[3]), t[4], kTau, 3, t[5]);
  };
  const test::OpResult r = test::run_op({target, shifted, depth, p, K, flow}, label);
  std::vector<float> inner;
  std::vector<double> expected;
  for (int64_t y = 1; y + 1 < kH; ++y)
    for (int64_t x = 1; x + 2 < kW; ++x) {
      inner.push_back(r.output[size_t(y * kW + x)]);
      expected.push_back(std::clamp(2.0 * kSlope / kTau - 2.0, 0.0, 1.0));
    }
  test::expect_close(inner, expected, 2e-3, 0.0, "G where the flow explains");
  for (float& v : flow.data) v = 0.0f;
  const test::OpResult none = test::run_op({target, brighter, depth, p, K, flow}, label);
  for (const float v : none.output) ASSERT_EQ(v, 0.0f);
  test::expect_error([&] { test::run_op({target, shifted, depth, p, K, flow}, [&](Graph& g, const std::vector<Tensor>& t) {
                 return rigid_error_label(g, t[0], t[1], t[2], hmp::pose_vec2mat(g, t[3]), t[4], kTau, 4, t[5]);
               }); },
               {"pool size must be odd", "4"});
}

// The distillation is the weighted mean of |F - R| / 20, so a constant offset c from the rigid
// flow R gives (|c_x| + |c_y|) / 40 whatever the weights; its gradient reaches the flow only.
TEST(Losses, RigidFlowDistillationPullsTheFlowToTheRigidFlow) {
  constexpr float kDepth = 4.0f, kCx = 0.3f, kCy = -0.2f;
  const HostTensor K = intrinsics(kH, kW);  // fx = fy = 8
  HostTensor p{Shape{1, 6}, {0.2f, -0.1f, 0.0f, 0.0f, 0.0f, 0.0f}};
  HostTensor depth{Shape{1, 1, kH, kW}, std::vector<float>(size_t(kH * kW), kDepth)};
  const size_t n = size_t(kH * kW);
  HostTensor flow{Shape{1, 2, kH, kW}, std::vector<float>(2 * n)};
  for (size_t i = 0; i < n; ++i) {
    flow.data[i] = 8.0f * 0.2f / kDepth + kCx;
    flow.data[n + i] = 8.0f * -0.1f / kDepth + kCy;
  }
  const std::vector<HostTensor> in = {smooth_image(kH, kW, 0.0f), smooth_image(kH, kW, 0.3f), depth, p, K, flow};
  auto loss = [](Graph& g, const std::vector<Tensor>& t) {
    return rigid_flow_distillation(g, t[0], t[1], t[2], hmp::pose_vec2mat(g, t[3]), t[4], t[5], LossConfig{});
  };
  const std::vector<float> dy{1.0f};
  const test::OpResult r = test::run_op(in, loss, &dy, marks(6, {2, 3, 5}));
  test::expect_close(r.output, {(std::abs(kCx) + std::abs(kCy)) / 40.0}, 1e-6, 1e-4, "distillation of an offset");
  // The texture gate changes the weights only (the smooth images keep some weight everywhere).
  const test::OpResult gated = test::run_op(in, [](Graph& g, const std::vector<Tensor>& t) {
    LossConfig l;
    l.flow_rigid_texture = 0.03f;
    return rigid_flow_distillation(g, t[0], t[1], t[2], hmp::pose_vec2mat(g, t[3]), t[4], t[5], l);
  });
  test::expect_close(gated.output, {(std::abs(kCx) + std::abs(kCy)) / 40.0}, 1e-6, 1e-4, "gated distillation");
  // A gate below every pixel's texture switches the target off everywhere.
  const test::OpResult closed = test::run_op(in, [](Graph& g, const std::vector<Tensor>& t) {
    LossConfig l;
    l.flow_rigid_texture = 1e-7f;
    return rigid_flow_distillation(g, t[0], t[1], t[2], hmp::pose_vec2mat(g, t[3]), t[4], t[5], l);
  });
  EXPECT_EQ(closed.output.at(0), 0.0f);
  for (const int i : {2, 3})
    for (const float v : r.grads[size_t(i)]) ASSERT_EQ(v, 0.0f);
  double norm = 0;
  for (const float v : r.grads[5]) norm += std::abs(v);
  EXPECT_GT(norm, 1e-3);
}

// L_seg's gradient goes to S only, with either label: central differences for S, and none reaches the depth or the
// pose through the label G.
TEST(Losses, MaskLabelLossTrainsTheMaskOnly) {
  enum { kDt, kDs, kFts, kFst, kPose, kK, kEdges, kS, kI, kJ, kCount };
  std::vector<HostTensor> in(kCount);
  in[kDt] = filled(Shape{1, 1, kH, kW}, 3.0f, 4.0f, 41);
  in[kDs] = filled(Shape{1, 1, kH, kW}, 3.0f, 4.0f, 42);
  in[kFts] = filled(Shape{1, 2, kH, kW}, -1.2f, 1.2f, 43);
  in[kFst] = in[kFts];
  for (float& v : in[kFst].data) v = -v;
  in[kPose] = pose(0.2f, 0.1f, 44);
  in[kK] = intrinsics(kH, kW);
  in[kEdges] = filled(Shape{1, 1, kH, kW}, 0.0f, 0.3f, 45);
  in[kS] = filled(Shape{1, 1, kH, kW}, 0.2f, 0.8f, 46);
  in[kI] = smooth_image(kH, kW, 0.0f);
  in[kJ] = smooth_image(kH, kW, 0.4f);
  LossConfig l;
  l.seg = 1.0f;
  l.seg_threshold = 0.5f;
  l.seg_error_threshold = 0.02f;
  auto seg = [&](Graph& g, const std::vector<Tensor>& t) {
    const Tensor T = hmp::pose_vec2mat(g, t[kPose]);
    const hmp::MotionParse p = hmp::parse_motion(g, t[kDt], t[kDs], t[kFts], t[kFst], T, t[kK]);
    return hmp_loss(g, t[kDt], t[kEdges], p, t[kFts], t[kFst], t[kS], l, T, t[kK], t[kI], t[kJ]).seg;
  };
  // rigid_error's G is 1 everywhere here (I_s is a phase-shifted I_t): a batch of one class,
  // which the balanced form gives no L_seg (its weight 2 (1 - p) is 0).
  l.seg_label = "rigid_error";
  const std::vector<float> G = test::run_op(in, [&](Graph& g, const std::vector<Tensor>& t) {
    return rigid_error_label(g, t[kI], t[kJ], t[kDt], hmp::pose_vec2mat(g, t[kPose]), t[kK], l.seg_error_threshold);
  }).output;
  for (const float v : G) ASSERT_EQ(v, 1.0f);
  l.seg_balance = true;
  EXPECT_EQ(test::run_op(in, seg).output[0], 0.0f);
  l.seg_balance_power = 0.5f;  // the same with the power form of the weights
  EXPECT_EQ(test::run_op(in, seg).output[0], 0.0f);
  l.seg_balance_power = 1.0f;
  for (const char* label : {"residual_flow", "rigid_error", "rigid_minus_flow"}) {
    for (const bool balance : {false, true}) {
      if (balance && std::string(label) == "rigid_error") continue;  // one class: above
      SCOPED_TRACE(std::string(label) + (balance ? ", balanced" : ""));
      l.seg_label = label;
      l.seg_balance = balance;
      std::vector<double> h(kCount, 1e-3);
      test::expect_directional_gradients(in, seg, marks(kCount, {kS}), h, 2e-2, 0.0, "L_seg");
      const std::vector<float> dy{1.0f};
      const test::OpResult r = test::run_op(in, seg, &dy, marks(kCount, {kDt, kPose, kS}));
      for (const int i : {int(kDt), int(kPose)})
        for (const float v : r.grads[size_t(i)]) ASSERT_EQ(v, 0.0f);
      double norm = 0;
      for (const float v : r.grads[kS]) norm += std::abs(v);
      EXPECT_GT(norm, 1e-3);
      EXPECT_GT(r.output[0], 0.0f);
    }
  }
  // A photometric label without the images is refused by name.
  test::expect_error([&] {
    test::run_op(in, [&](Graph& g, const std::vector<Tensor>& t) {
      const Tensor T = hmp::pose_vec2mat(g, t[kPose]);
      const hmp::MotionParse p = hmp::parse_motion(g, t[kDt], t[kDs], t[kFts], t[kFst], T, t[kK]);
      return hmp_loss(g, t[kDt], t[kEdges], p, t[kFts], t[kFst], t[kS], l, T, t[kK]).seg;
    });
  }, {"hmp_loss", "rigid_minus_flow", "I_t, I_s"});
}

// The balanced L_seg against the host formula from the device's own G and reliable pixels R:
// p = sum(G R) / sum(R), L = mean of R (2 (1 - p) G (-log S) + 2 p (1 - G) (-log(1 - S))).
TEST(Losses, BalancedMaskLabelWeighsBothClassesAlike) {
  enum { kDt, kDs, kFts, kFst, kPose, kK, kEdges, kS, kCount };
  std::vector<HostTensor> in(kCount);
  in[kDt] = filled(Shape{1, 1, kH, kW}, 3.0f, 4.0f, 51);
  in[kDs] = filled(Shape{1, 1, kH, kW}, 3.0f, 4.0f, 52);
  in[kFts] = filled(Shape{1, 2, kH, kW}, -1.2f, 1.2f, 53);
  in[kFst] = in[kFts];
  for (float& v : in[kFst].data) v = -0.9f * v;
  in[kPose] = pose(0.2f, 0.1f, 54);
  in[kK] = intrinsics(kH, kW);
  in[kEdges] = filled(Shape{1, 1, kH, kW}, 0.0f, 0.3f, 55);
  in[kS] = filled(Shape{1, 1, kH, kW}, 0.05f, 0.95f, 56);
  LossConfig l;
  l.seg = 1.0f;
  l.seg_threshold = 0.8f;
  auto parse = [&](Graph& g, const std::vector<Tensor>& t) {
    return hmp::parse_motion(g, t[kDt], t[kDs], t[kFts], t[kFst], hmp::pose_vec2mat(g, t[kPose]), t[kK]);
  };
  const std::vector<float> G = test::run_op(in, [&](Graph& g, const std::vector<Tensor>& t) {
    return residual_flow_label(g, t[kDt], hmp::pose_vec2mat(g, t[kPose]), t[kK], t[kFts], l.seg_threshold);
  }).output;
  const std::vector<float> R = test::run_op(in, [&](Graph& g, const std::vector<Tensor>& t) {
    return ops::mul(g, parse(g, t).visibility, hmp::flow_consistency(g, t[kFts], t[kFst]));
  }).output;
  double gr = 0, r = 0;
  for (size_t i = 0; i < G.size(); ++i) gr += double(G[i]) * R[i], r += R[i];
  const double p = gr / r;
  ASSERT_GT(p, 0.05);  // both classes present
  ASSERT_LT(p, 0.6);
  double expected = 0;
  for (size_t i = 0; i < G.size(); ++i) {
    const double s = in[kS].data[i];
    expected += R[i] * (2 * (1 - p) * G[i] * -std::log(s) + 2 * p * (1 - G[i]) * -std::log(1 - s));
  }
  expected /= double(G.size());
  double plain = 0;
  for (size_t i = 0; i < G.size(); ++i) {
    const double s = in[kS].data[i];
    plain += R[i] * (G[i] * -std::log(s) + (1 - G[i]) * -std::log(1 - s));
  }
  plain /= double(G.size());
  ASSERT_GT(std::abs(expected - plain), 0.05 * expected);  // the balance is visible in the value
  l.seg_balance = true;
  auto seg = [&] {
    return test::run_op(in, [&](Graph& g, const std::vector<Tensor>& t) {
      const Tensor T = hmp::pose_vec2mat(g, t[kPose]);
      return hmp_loss(g, t[kDt], t[kEdges], parse(g, t), t[kFts], t[kFst], t[kS], l, T, t[kK]).seg;
    }).output[0];
  };
  EXPECT_NEAR(seg(), expected, 1e-4 * expected);
  // seg_balance_power gamma: weights 2 (1 - p)^gamma / z and 2 p^gamma / z, z = (1 - p)^gamma + p^gamma,
  // between the balanced (gamma 1) and the plain (gamma -> 0) values.
  for (const double gamma : {0.5, 0.25}) {
    SCOPED_TRACE(gamma);
    const double a = std::pow(1 - p, gamma), b = std::pow(p, gamma), z = a + b;
    double partial = 0;
    for (size_t i = 0; i < G.size(); ++i) {
      const double s = in[kS].data[i];
      partial += R[i] * (2 * a / z * G[i] * -std::log(s) + 2 * b / z * (1 - G[i]) * -std::log(1 - s));
    }
    partial /= double(G.size());
    ASSERT_GT(partial, std::min(expected, plain));
    ASSERT_LT(partial, std::max(expected, plain));
    l.seg_balance_power = float(gamma);
    EXPECT_NEAR(seg(), partial, 1e-4 * partial);
  }
}

}  // namespace
}  // namespace epc::train
