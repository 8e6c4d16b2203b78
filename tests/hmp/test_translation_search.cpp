// The translation-length search (hmp/translation_search.hpp) against a double CPU reference of
// the same scan, on a textured image pair synthesised by a known camera motion: the searched
// length is the true one within the grid's step wherever MotionNet's guess starts (0.6x, 1.5x),
// the direction and the rotation are kept, the gradient is the chosen scale on the translation
// and 1 on the rotation, and fewer than two candidates leave the pose alone.
#include <gtest/gtest.h>

#include <cmath>

#include "hmp/geometry.hpp"
#include "hmp/translation_search.hpp"
#include "tests/reference/geometry_ref.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

using test::HostTensor;
constexpr int64_t kN = 2, kH = 48, kW = 96;
constexpr int kCandidates = 25;
const ref::Dims kDims{kN, kH, kW};

struct Scene {
  HostTensor image_t, image_s, depth, K;
  std::vector<double> true_pose;  // [N,6]
};

// A street-like pair: depth from a ground plane below the horizon and a wall above it, a
// smooth texture of a few sines per channel, and I_t synthesised from I_s by the true motion.
Scene make_scene() {
  Scene s;
  s.K = {Shape{kN, 4}, {}};
  for (int b = 0; b < kN; ++b) s.K.data.insert(s.K.data.end(), {60.f, 60.f, 47.5f, 20.f});
  s.depth = {Shape{kN, 1, kH, kW}, std::vector<float>(size_t(kN * kH * kW))};
  s.image_s = {Shape{kN, 3, kH, kW}, std::vector<float>(size_t(kN * 3 * kH * kW))};
  for (int64_t b = 0; b < kN; ++b)
    for (int64_t y = 0; y < kH; ++y)
      for (int64_t x = 0; x < kW; ++x) {
        const double below = (double(y) - 20.0) / 60.0;  // ray slope below the horizon
        const double z = below > 0.05 ? std::min(1.6 / below, 30.0) : 30.0;
        s.depth.data[size_t((b * kH + y) * kW + x)] = float(z);
        const double u = double(x), v = double(y);
        for (int c = 0; c < 3; ++c)
          s.image_s.data[size_t(((b * 3 + c) * kH + y) * kW + x)] =
              float(0.5 + 0.2 * std::sin(0.61 * u + 0.37 * v + c) + 0.15 * std::sin(0.23 * u - 0.83 * v + 2.0 * c) +
                    0.1 * std::sin(1.1 * u + 0.45 * v + double(b)));
      }
  s.true_pose = {0.05, 0.01, -0.8, 0.002, -0.01, 0.001,  //
                 -0.1, 0.0, -0.5, -0.004, 0.015, 0.0};
  const std::vector<double> T = ref::pose_vec2mat(s.true_pose, kN);
  const std::vector<double> warped = ref::inverse_warp(test::to_double(s.image_s.data), 3, test::to_double(s.depth.data),
                                                       T, test::to_double(s.K.data), kDims);
  s.image_t = {s.image_s.shape, std::vector<float>(warped.begin(), warped.end())};
  return s;
}

// The scan in double: per element the scale the device should choose.
std::vector<double> reference_scales(const Scene& s, const std::vector<double>& pose) {
  const std::vector<double> it = test::to_double(s.image_t.data), is = test::to_double(s.image_s.data);
  const std::vector<double> d = test::to_double(s.depth.data), K = test::to_double(s.K.data);
  std::vector<std::vector<double>> err, valid;
  for (int k = 0; k < kCandidates; ++k) {
    std::vector<double> p = pose;
    for (int64_t b = 0; b < kN; ++b)
      for (int i = 0; i < 3; ++i) p[size_t(b * 6 + i)] *= hmp::translation_candidate(k, kCandidates);
    std::vector<double> v;
    const std::vector<double> w = ref::inverse_warp(is, 3, d, ref::pose_vec2mat(p, kN), K, kDims, &v);
    std::vector<double> e(size_t(kN * kH * kW));
    for (int64_t b = 0; b < kN; ++b)
      for (int64_t i = 0; i < kH * kW; ++i)
        for (int c = 0; c < 3; ++c)
          e[size_t(b * kH * kW + i)] += std::abs(it[size_t((b * 3 + c) * kH * kW + i)] - w[size_t((b * 3 + c) * kH * kW + i)]) / 3;
    err.push_back(e);
    valid.push_back(v);
  }
  std::vector<double> scales;
  for (int64_t b = 0; b < kN; ++b) {
    std::vector<double> m(kCandidates, 0.0);
    for (int64_t i = 0; i < kH * kW; ++i) {
      bool inside = true;
      for (int k = 0; k < kCandidates; ++k) inside = inside && valid[size_t(k)][size_t(b * kH * kW + i)] > 0;
      if (!inside) continue;
      for (int k = 0; k < kCandidates; ++k) m[size_t(k)] += err[size_t(k)][size_t(b * kH * kW + i)] / double(kH * kW);
    }
    double best = 1e30, num = 0, den = 0;
    for (double v : m) best = std::min(best, v + 1e-6);
    for (int k = 0; k < kCandidates; ++k) {
      const double w = std::exp(-100.0 * ((m[size_t(k)] + 1e-6) / best - 1.0));
      num += w * hmp::translation_candidate(k, kCandidates);
      den += w;
    }
    scales.push_back(num / den);
  }
  return scales;
}

HostTensor pose_tensor(const std::vector<double>& p) { return {Shape{kN, 6}, std::vector<float>(p.begin(), p.end())}; }

test::DeviceOp search(int candidates) {
  return [candidates](Graph& g, const std::vector<Tensor>& in) {
    return hmp::search_translation_scale(g, in[0], in[1], in[2], in[3], in[4], candidates);
  };
}

TEST(TranslationSearch, CandidatesSpanHalfToTwiceWithOneInTheMiddle) {
  EXPECT_FLOAT_EQ(hmp::translation_candidate(0, 25), 0.5f);
  EXPECT_FLOAT_EQ(hmp::translation_candidate(12, 25), 1.0f);
  EXPECT_FLOAT_EQ(hmp::translation_candidate(24, 25), 2.0f);
}

TEST(TranslationSearch, FindsTheTrueLengthAndKeepsDirectionAndRotation) {
  const Scene s = make_scene();
  std::vector<double> guess = s.true_pose;
  const double start[kN] = {0.6, 1.5};  // MotionNet's length error on the two elements
  for (int64_t b = 0; b < kN; ++b)
    for (int i = 0; i < 3; ++i) guess[size_t(b * 6 + i)] *= start[b];
  const std::vector<double> want = reference_scales(s, guess);
  const auto r = test::run_op({s.image_t, s.image_s, s.depth, pose_tensor(guess), s.K}, search(kCandidates));
  ASSERT_EQ(r.shape, (Shape{kN, 6}));
  const double step = std::exp2(2.0 / (kCandidates - 1));
  for (int64_t b = 0; b < kN; ++b) {
    const double chosen = r.output[size_t(b * 6 + 2)] / guess[size_t(b * 6 + 2)];
    EXPECT_NEAR(chosen, want[size_t(b)], 1e-3 * want[size_t(b)]) << "element " << b;
    // The true length within one step of the grid.
    const double length_ratio = chosen * start[b];
    EXPECT_GT(length_ratio, 1.0 / step) << "element " << b;
    EXPECT_LT(length_ratio, step) << "element " << b;
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(r.output[size_t(b * 6 + i)], chosen * guess[size_t(b * 6 + i)], 1e-6) << "translation " << i;
      EXPECT_EQ(r.output[size_t(b * 6 + 3 + i)], float(guess[size_t(b * 6 + 3 + i)])) << "rotation " << i;
    }
  }
}

TEST(TranslationSearch, GradientIsTheChosenScaleOnTheTranslation) {
  const Scene s = make_scene();
  std::vector<double> guess = s.true_pose;
  for (int i = 0; i < 3; ++i) guess[size_t(i)] *= 0.7;
  std::vector<float> dy(size_t(kN * 6));
  for (size_t i = 0; i < dy.size(); ++i) dy[i] = 0.5f + 0.25f * float(i);
  const auto r = test::run_op({s.image_t, s.image_s, s.depth, pose_tensor(guess), s.K}, search(kCandidates), &dy,
                              {false, false, false, true, false});
  ASSERT_EQ(r.grads[3].size(), dy.size());
  for (int64_t b = 0; b < kN; ++b) {
    const double chosen = r.output[size_t(b * 6 + 2)] / guess[size_t(b * 6 + 2)];
    for (int i = 0; i < 6; ++i) {
      const size_t j = size_t(b * 6 + i);
      EXPECT_NEAR(r.grads[3][j], (i < 3 ? chosen : 1.0) * dy[j], 1e-5 * std::abs(dy[j])) << "element " << b << " entry " << i;
    }
  }
}

TEST(TranslationSearch, FewerThanTwoCandidatesLeaveThePose) {
  const Scene s = make_scene();
  std::vector<double> guess = s.true_pose;
  guess[2] *= 0.5;
  for (int c : {0, 1}) {
    const auto r = test::run_op({s.image_t, s.image_s, s.depth, pose_tensor(guess), s.K}, search(c));
    for (size_t i = 0; i < guess.size(); ++i) EXPECT_EQ(r.output[i], float(guess[i])) << c << " candidates";
  }
}

}  // namespace
}  // namespace epc
