// hmp::smoothness (order 1 and 2), hmp::edge_affinity (both forms) and
// hmp::motion_smoothness: forward vs the CPU reference, backward vs central finite
// differences of the double reference, identities, bitwise replay and bad inputs.
//
// Finite differences need the sampled points away from the kinks of |.| (a difference of 0)
// and of max (a tie): random inputs put every difference further than 1e-4 from the kink
// (checked), 10x the FD step h = 1e-5.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "engine/error.hpp"
#include "hmp/smoothness.hpp"
#include "tests/reference/smoothness_ref.hpp"
#include "tests/support/kernel_variants.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

using test::HostTensor;
using test::random_tensor;

int dim(const Shape& s, int i) { return int(s[size_t(i)]); }

struct SmoothCase {
  Shape d, image;
};
// Batch > 1 with odd sizes, a vec4-aligned width, K = 2 with a grey image, the smallest sizes.
const SmoothCase kSmooth[] = {{Shape{2, 1, 7, 9}, Shape{2, 3, 7, 9}},
                              {Shape{1, 1, 4, 8}, Shape{1, 3, 4, 8}},
                              {Shape{3, 2, 5, 6}, Shape{3, 1, 5, 6}},
                              {Shape{1, 1, 3, 3}, Shape{1, 3, 3, 3}}};

std::function<std::vector<double>(const std::vector<std::vector<double>>&)> smooth_ref(const SmoothCase& c, int order) {
  return [=](const std::vector<std::vector<double>>& in) {
    return std::vector<double>{ref::smoothness<double>(in[0], in[1], dim(c.d, 0), dim(c.d, 1), dim(c.image, 1),
                                                       dim(c.d, 2), dim(c.d, 3), order)};
  };
}

// Smallest |first| or |second| difference of d along x and y (the kinks of the loss).
double min_difference(const HostTensor& d, int order) {
  const int P = dim(d.shape, 0) * dim(d.shape, 1), H = dim(d.shape, 2), W = dim(d.shape, 3);
  auto at = [&](int p, int y, int x) { return double(d.data[(size_t(p) * H + y) * W + x]); };
  double m = 1e9;
  for (int p = 0; p < P; ++p)
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        if (order == 1) {
          if (x + 1 < W) m = std::min(m, std::abs(at(p, y, x + 1) - at(p, y, x)));
          if (y + 1 < H) m = std::min(m, std::abs(at(p, y + 1, x) - at(p, y, x)));
        } else {
          if (x >= 1 && x + 1 < W) m = std::min(m, std::abs(at(p, y, x - 1) - 2 * at(p, y, x) + at(p, y, x + 1)));
          if (y >= 1 && y + 1 < H) m = std::min(m, std::abs(at(p, y - 1, x) - 2 * at(p, y, x) + at(p, y + 1, x)));
        }
      }
  return m;
}

Tensor smooth_op(Graph& g, const std::vector<Tensor>& in, int order) { return hmp::smoothness(g, in[0], in[1], order); }

TEST(Smoothness, ForwardMatchesReference) {
  for (int order : {1, 2})
    for (const auto& c : kSmooth) {
      HostTensor d = random_tensor(c.d, 51, 0.1f, 1.f), img = random_tensor(c.image, 52, 0.f, 1.f);
      auto r = test::run_op({d, img}, [&](Graph& g, const std::vector<Tensor>& in) { return smooth_op(g, in, order); });
      EXPECT_EQ(r.shape, Shape{1});
      // Float32 partial sums of O(100) terms <= 2, reduced by ops::sum: 1e-6 relative; exp()
      // on the device is within a few ulp.
      test::expect_close(r.output, smooth_ref(c, order)({test::to_double(d.data), test::to_double(img.data)}), 1e-6,
                         1e-5, "smoothness order " + std::to_string(order) + " " + c.d.str());
    }
  // Order 1 also works on the smallest image, 2x2.
  SmoothCase tiny{Shape{2, 1, 2, 2}, Shape{2, 3, 2, 2}};
  HostTensor d = random_tensor(tiny.d, 53), img = random_tensor(tiny.image, 54, 0.f, 1.f);
  auto r = test::run_op({d, img}, [&](Graph& g, const std::vector<Tensor>& in) { return smooth_op(g, in, 1); });
  test::expect_close(r.output, smooth_ref(tiny, 1)({test::to_double(d.data), test::to_double(img.data)}), 1e-6, 1e-5,
                     "smoothness 2x2");
}

TEST(Smoothness, BackwardMatchesFiniteDifferences) {
  for (int order : {1, 2})
    for (const auto& c : kSmooth) {
      HostTensor d = random_tensor(c.d, 55, 0.1f, 1.f), img = random_tensor(c.image, 56, 0.f, 1.f);
      ASSERT_GT(min_difference(d, order), 1e-4) << "sample sits on a kink of |.|";
      std::vector<float> dy = {0.75f};
      auto r = test::run_op({d, img}, [&](Graph& g, const std::vector<Tensor>& in) { return smooth_op(g, in, order); }, &dy,
                            {true, false});
      // Piecewise linear in d: the central difference is exact up to double rounding; the
      // device sums at most 6 float terms per element.
      test::expect_close(r.grads[0], test::finite_difference(smooth_ref(c, order), {d, img}, 0, dy), 1e-7, 1e-5,
                         "smoothness grad order " + std::to_string(order) + " " + c.d.str());
    }
}

TEST(Smoothness, ConstantAndPlanarMapsAreSmooth) {
  const Shape s{2, 1, 6, 8};
  HostTensor img = random_tensor(Shape{2, 3, 6, 8}, 57, 0.f, 1.f);
  HostTensor flat{s, std::vector<float>(96, 3.5f)}, ramp{s, std::vector<float>(96)};
  for (int i = 0; i < 96; ++i) ramp.data[size_t(i)] = 0.25f * float(i % 8) + 0.5f * float((i / 8) % 6);  // d = a x + b y
  std::vector<float> dy = {1.0f};
  for (int order : {1, 2}) {
    auto r = test::run_op({flat, img}, [&](Graph& g, const std::vector<Tensor>& in) { return smooth_op(g, in, order); }, &dy,
                          {true, false});
    EXPECT_EQ(r.output[0], 0.0f) << "order " << order;
    for (float v : r.grads[0]) EXPECT_EQ(v, 0.0f);  // sign(0) = 0
  }
  // A plane has zero second differences (exactly: the values are multiples of 1/4).
  auto r = test::run_op({ramp, img}, [&](Graph& g, const std::vector<Tensor>& in) { return smooth_op(g, in, 2); });
  EXPECT_EQ(r.output[0], 0.0f);
}

TEST(EdgeAffinity, ForwardAndBackwardMatchReference) {
  for (const Shape& s : {Shape{2, 1, 7, 9}, Shape{1, 1, 4, 8}, Shape{3, 1, 2, 5}})
    for (int form : {0, 1}) {
      HostTensor e = random_tensor(s, 58, 0.f, 1.f);  // distinct values: no max ties
      HostTensor dk = random_tensor(Shape{s[0], 2, s[2], s[3]}, 59);
      const float alpha = 10.0f;
      auto op = [&](Graph& g, const std::vector<Tensor>& in) {
        return hmp::edge_affinity(g, in[0], alpha, form == 0 ? hmp::Affinity::Exp : hmp::Affinity::OneMinus);
      };
      auto r = test::run_op({e}, op, &dk.data);
      auto fn = [&](const std::vector<std::vector<double>>& in) {
        return ref::edge_affinity<double>(in[0], dim(s, 0), dim(s, 2), dim(s, 3), double(alpha), form);
      };
      const std::string what = "edge_affinity form " + std::to_string(form) + " " + s.str();
      EXPECT_EQ(r.shape, (Shape{s[0], 2, s[2], s[3]}));
      test::expect_close(r.output, fn({test::to_double(e.data)}), 1e-7, 4e-6, what);  // exp(): a few ulp
      test::expect_close(r.grads[0], test::finite_difference(fn, {e}, 0, dk.data), 1e-6, 1e-4, what + " grad");
    }
}

TEST(EdgeAffinity, TiesSendTheGradientToTheFirstPixel) {
  HostTensor e{Shape{1, 1, 1, 3}, {0.5f, 0.5f, 0.2f}};
  HostTensor dk{Shape{1, 2, 1, 3}, {1.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f}};  // only the pair (0, 1)
  auto r = test::run_op({e}, [](Graph& g, const std::vector<Tensor>& in) { return hmp::edge_affinity(g, in[0], 2.0f); }, &dk.data);
  EXPECT_NEAR(r.grads[0][0], -2.0f * std::exp(-1.0f), 1e-6f);
  EXPECT_EQ(r.grads[0][1], 0.0f);
  EXPECT_EQ(r.output[2], 0.0f);  // the last column has no right neighbour
}

struct MotionCase {
  Shape m;
};
const Shape kMotion[] = {Shape{2, 3, 7, 9}, Shape{1, 3, 4, 8}, Shape{2, 1, 2, 3}, Shape{1, 3, 5, 5}};

std::function<std::vector<double>(const std::vector<std::vector<double>>&)> motion_ref(const Shape& s) {
  return [=](const std::vector<std::vector<double>>& in) {
    return ref::motion_smoothness<double>(in[0], in[1], in[2], dim(s, 0), dim(s, 1), dim(s, 2), dim(s, 3), true);
  };
}

TEST(MotionSmoothness, ForwardAndBackwardMatchReference) {
  for (const Shape& s : kMotion) {
    const Shape ks{s[0], 2, s[2], s[3]}, ms{s[0], 1, s[2], s[3]};
    HostTensor M = random_tensor(s, 60), kap = random_tensor(ks, 61, 0.f, 1.f), S = random_tensor(ms, 62, 0.f, 1.f);
    HostTensor dy = random_tensor(ms, 63);
    auto r = test::run_op({M, kap, S}, [](Graph& g, const std::vector<Tensor>& in) {
      return hmp::motion_smoothness(g, in[0], in[1], in[2]);
    }, &dy.data);
    auto fn = motion_ref(s);
    const std::string what = "motion_smoothness " + s.str();
    EXPECT_EQ(r.shape, ms);
    test::expect_close(r.output, fn({test::to_double(M.data), test::to_double(kap.data), test::to_double(S.data)}), 1e-6,
                       1e-5, what);
    // Sums of <= 5 float terms per channel, piecewise smooth: 1e-5 relative + 1e-6 absolute.
    // (kappa's entries of pairs that leave the image get gradient 0, as the FD sees.)
    for (size_t which = 0; which < 3; ++which)
      test::expect_close(r.grads[which], test::finite_difference(fn, {M, kap, S}, which, dy.data), 1e-6, 1e-5,
                         what + " d/input" + std::to_string(which));
  }
}

TEST(MotionSmoothness, ChainsThroughEdgeAffinityToTheEdgeMap) {
  const Shape s{2, 3, 5, 7}, es{2, 1, 5, 7};
  HostTensor M = random_tensor(s, 64), E = random_tensor(es, 65, 0.f, 1.f), S = random_tensor(es, 66, 0.f, 1.f);
  HostTensor dy = random_tensor(es, 67);
  const float alpha = 3.0f;
  auto r = test::run_op({M, E, S}, [&](Graph& g, const std::vector<Tensor>& in) {
    return hmp::motion_smoothness(g, in[0], hmp::edge_affinity(g, in[1], alpha), in[2]);
  }, &dy.data);
  auto fn = [&](const std::vector<std::vector<double>>& in) {
    auto k = ref::edge_affinity<double>(in[1], 2, 5, 7, double(alpha), 0);
    return ref::motion_smoothness<double>(in[0], k, in[2], 2, 3, 5, 7, true);
  };
  test::expect_close(r.grads[1], test::finite_difference(fn, {M, E, S}, 1, dy.data), 1e-6, 1e-4, "d L_ms / d E");
}

TEST(MotionSmoothness, ConstantFieldOnlyPaysItsMagnitude) {
  const Shape s{1, 3, 4, 6}, es{1, 1, 4, 6};
  HostTensor M{s, std::vector<float>(72)}, kap = random_tensor(Shape{1, 2, 4, 6}, 68, 0.f, 1.f);
  for (int i = 0; i < 72; ++i) M.data[size_t(i)] = i < 24 ? 0.5f : (i < 48 ? -1.0f : 2.0f);
  HostTensor ones{es, std::vector<float>(24, 1.0f)};
  auto r = test::run_op({M, kap, ones}, [](Graph& g, const std::vector<Tensor>& in) {
    return hmp::motion_smoothness(g, in[0], in[1], in[2]);
  });
  for (float v : r.output) EXPECT_NEAR(v, 0.25f + 1.0f + 4.0f, 1e-6f);
}

TEST(Smoothness, ReplaysAreBitwiseIdentical) {
  HostTensor d = random_tensor(Shape{2, 1, 16, 20}, 69), img = random_tensor(Shape{2, 3, 16, 20}, 70, 0.f, 1.f);
  std::vector<float> dy = {1.0f};
  for (int order : {1, 2})
    test::expect_bitwise_replay({d, img}, [&](Graph& g, const std::vector<Tensor>& in) { return smooth_op(g, in, order); }, &dy,
                                "smoothness " + std::to_string(order));
  HostTensor M = random_tensor(Shape{2, 3, 16, 20}, 71), E = random_tensor(Shape{2, 1, 16, 20}, 72, 0.f, 1.f);
  HostTensor dm = random_tensor(Shape{2, 1, 16, 20}, 73);
  test::expect_bitwise_replay({M, E, E}, [](Graph& g, const std::vector<Tensor>& in) {
    return hmp::motion_smoothness(g, in[0], hmp::edge_affinity(g, in[1], 5.0f), in[2]);
  }, &dm.data, "motion_smoothness(edge_affinity)");
}

// Through texel buffers (lavapipe's default) and storage buffers, the same bits: the
// edge-aware smoothness of both orders (vec4 rows and odd ones), and the masked motion
// smoothness through edge_affinity with every gradient.
TEST(Smoothness, TexelAndStorageBufferPathsAgreeBitwise) {
  if (!test::supports_variant(KernelVariant::Lanes8)) GTEST_SKIP() << "no lanes8 on this device";
  std::vector<float> dy = {1.0f};
  for (const int w : {20, 17}) {
    HostTensor d = random_tensor(Shape{2, 1, 16, w}, 74), img = random_tensor(Shape{2, 3, 16, w}, 75, 0.f, 1.f);
    for (int order : {1, 2})
      test::expect_texel_inputs_agree({d, img}, [&](Graph& g, const std::vector<Tensor>& in) { return smooth_op(g, in, order); },
                                      &dy, "smoothness_bwd_texel", true,
                                      "smoothness " + std::to_string(order) + " W " + std::to_string(w));
  }
  HostTensor M = random_tensor(Shape{2, 3, 16, 20}, 76), E = random_tensor(Shape{2, 1, 16, 20}, 77, 0.f, 1.f);
  HostTensor S = random_tensor(Shape{2, 1, 16, 20}, 78, 0.f, 1.f), dm = random_tensor(Shape{2, 1, 16, 20}, 79);
  for (const char* k : {"motion_smoothness_texel", "motion_smoothness_bwd_motion_texel", "motion_smoothness_bwd_kappa_texel"})
    test::expect_texel_inputs_agree({M, E, S}, [](Graph& g, const std::vector<Tensor>& in) {
      return hmp::motion_smoothness(g, in[0], hmp::edge_affinity(g, in[1], 5.0f), in[2]);
    }, &dm.data, k, true, std::string("motion_smoothness(edge_affinity): ") + k);
}

void expect_rejected(const std::function<void()>& call, const std::vector<std::string>& words) {
  try {
    call();
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    for (const auto& w : words) EXPECT_NE(std::string(e.what()).find(w), std::string::npos) << e.what() << " lacks " << w;
  }
}

TEST(Smoothness, BadInputsThrowAndRecordNothing) {
  Graph g(test::ctx());
  Tensor d = g.input(Shape{2, 1, 8, 8}, "d"), img = g.input(Shape{2, 3, 8, 8}, "img");
  Tensor img_bad = g.input(Shape{2, 3, 8, 9}, "img_bad"), d3 = g.input(Shape{1, 8, 8}, "d3");
  Tensor tiny = g.input(Shape{1, 1, 2, 8}, "tiny"), tiny_img = g.input(Shape{1, 3, 2, 8}, "tiny_img");
  Tensor M = g.input(Shape{2, 3, 8, 8}, "M"), kap = g.input(Shape{2, 2, 8, 8}, "kap");
  Tensor kap_bad = g.input(Shape{2, 1, 8, 8}, "kap_bad"), S_bad = g.input(Shape{2, 1, 7, 8}, "S_bad");
  Tensor E2 = g.input(Shape{2, 2, 8, 8}, "E2");
  const size_t before = g.rec().command_count();
  expect_rejected([&] { hmp::smoothness(g, d, img_bad, 1); }, {"smoothness", "[2, 1, 8, 8]", "[2, 3, 8, 9]"});
  expect_rejected([&] { hmp::smoothness(g, d3, img, 1); }, {"smoothness", "[1, 8, 8]"});
  expect_rejected([&] { hmp::smoothness(g, d, img, 3); }, {"smoothness", "order"});
  expect_rejected([&] { hmp::smoothness(g, tiny, tiny_img, 2); }, {"smoothness", "[1, 1, 2, 8]"});
  expect_rejected([&] { hmp::edge_affinity(g, E2, 1.0f); }, {"edge_affinity", "[2, 2, 8, 8]"});
  expect_rejected([&] { hmp::edge_affinity(g, d, -1.0f); }, {"edge_affinity", "alpha"});
  expect_rejected([&] { hmp::motion_smoothness(g, M, kap_bad, d); }, {"motion_smoothness", "[2, 1, 8, 8]", "[2, 3, 8, 8]"});
  expect_rejected([&] { hmp::motion_smoothness(g, M, kap, S_bad); }, {"motion_smoothness", "[2, 1, 7, 8]", "[2, 3, 8, 8]"});
  expect_rejected([&] { hmp::motion_smoothness(g, M, kap, Tensor()); }, {"motion_smoothness", "mask"});
  EXPECT_EQ(g.rec().command_count(), before);
  EXPECT_FALSE(g.rec().poisoned());
}

}  // namespace
}  // namespace epc
