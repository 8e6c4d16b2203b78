// hmp::normals_from_depth, hmp::depth_normal_smoothness, hmp::normal_smoothness and
// hmp::dne_losses: forward vs the CPU reference, backward vs central finite differences of
// the double reference, planes (fronto-parallel -> (0, 0, -1), tilted -> the analytic normal,
// zero 3D-ASAP loss on a plane), bitwise replay and bad inputs.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "engine/error.hpp"
#include "engine/ops/elementwise.hpp"
#include "hmp/losses.hpp"
#include "hmp/normals.hpp"
#include "hmp/smoothness.hpp"
#include "tests/reference/losses_ref.hpp"
#include "tests/reference/normals_ref.hpp"
#include "tests/reference/smoothness_ref.hpp"
#include "tests/support/kernel_variants.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

using test::HostTensor;
using test::random_tensor;

int dim(const Shape& s, int i) { return int(s[size_t(i)]); }

// Intrinsics of a camera with a ~90 degree field of view, per batch element slightly different.
HostTensor intrinsics(const Shape& depth) {
  const int N = dim(depth, 0), H = dim(depth, 2), W = dim(depth, 3);
  HostTensor K{Shape{N, 4}, {}};
  for (int n = 0; n < N; ++n) {
    const float f = 0.5f * float(W) * (1.0f + 0.1f * float(n));
    K.data.insert(K.data.end(), {f, f * 1.05f, 0.5f * float(W - 1) + 0.3f, 0.5f * float(H - 1) - 0.2f});
  }
  return K;
}

// Depth of the plane n . X = c along the ray of every pixel.
HostTensor plane_depth(const Shape& s, const HostTensor& K, const std::array<double, 3>& nrm, double c) {
  HostTensor d{s, std::vector<float>(size_t(s.numel()))};
  const int N = dim(s, 0), H = dim(s, 2), W = dim(s, 3);
  for (int n = 0; n < N; ++n)
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const float* k = &K.data[size_t(n) * 4];
        const double rx = (double(x) - k[2]) / k[0], ry = (double(y) - k[3]) / k[1];
        d.data[(size_t(n) * H + y) * W + x] = float(c / (nrm[0] * rx + nrm[1] * ry + nrm[2]));
      }
  return d;
}

const Shape kShapes[] = {Shape{2, 1, 7, 9}, Shape{1, 1, 4, 8}, Shape{3, 1, 5, 6}, Shape{1, 1, 2, 2}};

std::function<std::vector<double>(const std::vector<std::vector<double>>&)> normals_ref(const Shape& s) {
  return [=](const std::vector<std::vector<double>>& in) {
    return ref::normals_from_depth<double>(in[0], in[1], dim(s, 0), dim(s, 2), dim(s, 3));
  };
}

TEST(Normals, ForwardMatchesReference) {
  for (const auto& s : kShapes) {
    HostTensor d = random_tensor(s, 81, 2.f, 10.f), K = intrinsics(s);
    auto r = test::run_op({d, K}, [](Graph& g, const std::vector<Tensor>& in) { return hmp::normals_from_depth(g, in[0], in[1]); });
    EXPECT_EQ(r.shape, (Shape{s[0], 3, s[2], s[3]}));
    // Unit vectors from sums of 8 float cross products of point differences ~D/f: the
    // direction is good to ~1e-6 except where the sum nearly cancels; 2e-5 absolute.
    test::expect_close(r.output, normals_ref(s)({test::to_double(d.data), test::to_double(K.data)}), 2e-5, 0,
                       "normals " + s.str());
  }
}

TEST(Normals, PlanesGiveTheirNormal) {
  const Shape s{2, 1, 6, 9};
  HostTensor K = intrinsics(s);
  // Fronto-parallel (z = 4) and a tilted plane, normals facing the camera (n_z < 0, c < 0).
  const double t = 1.0 / std::sqrt(0.3 * 0.3 + 0.2 * 0.2 + 1.0);
  const std::array<double, 3> tilted{0.3 * t, -0.2 * t, -1.0 * t};
  for (const auto& [nrm, c] : {std::pair{std::array<double, 3>{0, 0, -1}, -4.0}, std::pair{tilted, -5.0 * t}}) {
    HostTensor d = plane_depth(s, K, nrm, c);
    auto r = test::run_op({d, K}, [](Graph& g, const std::vector<Tensor>& in) { return hmp::normals_from_depth(g, in[0], in[1]); });
    const size_t hw = size_t(s[2] * s[3]);
    for (size_t n = 0; n < 2; ++n)
      for (size_t i = 0; i < hw; ++i)  // every pixel, borders and corners included
        for (size_t a = 0; a < 3; ++a)
          EXPECT_NEAR(r.output[(n * 3 + a) * hw + i], nrm[a], 2e-5) << "pixel " << i << " axis " << a;
  }
}

TEST(Normals, BackwardMatchesFiniteDifferences) {
  for (const auto& s : {Shape{2, 1, 5, 6}, Shape{1, 1, 4, 8}, Shape{1, 1, 2, 3}}) {
    HostTensor d = random_tensor(s, 82, 2.f, 4.f), K = intrinsics(s);
    HostTensor dy = random_tensor(Shape{s[0], 3, s[2], s[3]}, 83);
    auto r = test::run_op({d, K}, [](Graph& g, const std::vector<Tensor>& in) { return hmp::normals_from_depth(g, in[0], in[1]); },
                          &dy.data, {true, false});
    // Smooth in D (|v| >> 0); float32 products of ~9 window terms of magnitude 1/|v| ~ f^2/D^2.
    test::expect_close(r.grads[0], test::finite_difference(normals_ref(s), {d, K}, 0, dy.data, 1e-5), 1e-5, 2e-4,
                       "normals grad " + s.str());
  }
}

std::function<std::vector<double>(const std::vector<std::vector<double>>&)> asap_ref(const Shape& s) {
  return [=](const std::vector<std::vector<double>>& in) {
    return ref::depth_normal_smoothness<double>(in[0], in[1], in[2], in[3], dim(s, 0), dim(s, 2), dim(s, 3));
  };
}

// Random normals near the camera-facing direction (denominators far from the 1e-4 cut).
HostTensor random_normals(const Shape& s, uint32_t seed) {
  HostTensor n = random_tensor(Shape{s[0], 3, s[2], s[3]}, seed, -0.4f, 0.4f);
  const size_t hw = size_t(s[2] * s[3]);
  for (size_t b = 0; b < size_t(s[0]); ++b)
    for (size_t i = 0; i < hw; ++i) n.data[(b * 3 + 2) * hw + i] -= 1.0f;
  return n;
}

TEST(DepthNormal, ForwardAndBackwardMatchReference) {
  for (const auto& s : {Shape{2, 1, 7, 9}, Shape{1, 1, 4, 8}, Shape{2, 1, 3, 2}}) {
    HostTensor d = random_tensor(s, 84, 2.f, 6.f), K = intrinsics(s), nrm = random_normals(s, 85);
    HostTensor kap = random_tensor(Shape{s[0], 2, s[2], s[3]}, 86, 0.f, 1.f), dy = random_tensor(s, 87);
    auto op = [](Graph& g, const std::vector<Tensor>& in) {
      return hmp::depth_normal_smoothness(g, in[0], in[1], in[2], in[3]);
    };
    auto r = test::run_op({d, nrm, K, kap}, op, &dy.data, {true, true, false, true});
    auto fn = asap_ref(s);
    const std::string what = "depth_normal_smoothness " + s.str();
    EXPECT_EQ(r.shape, s);
    test::expect_close(r.output, fn({test::to_double(d.data), test::to_double(nrm.data), test::to_double(K.data),
                                     test::to_double(kap.data)}),
                       1e-5, 1e-5, what);  // depths ~5 through one float division
    // Piecewise smooth (the random samples keep every |D(j) - psi| > 1e-3); float32 rounding of
    // the ratio (n . r_i) / (n . r_j) times D ~ 5: 1e-4 relative + 1e-5 absolute.
    for (size_t which : {size_t(0), size_t(1), size_t(3)})
      test::expect_close(r.grads[which], test::finite_difference(fn, {d, nrm, K, kap}, which, dy.data), 1e-5, 1e-4,
                         what + " d/input" + std::to_string(which));
  }
}

TEST(DepthNormal, PlaneNormalsPredictThePlane) {
  const Shape s{2, 1, 6, 8};
  HostTensor K = intrinsics(s);
  const double t = 1.0 / std::sqrt(0.25 * 0.25 + 0.4 * 0.4 + 1.0);
  HostTensor d = plane_depth(s, K, {0.25 * t, 0.4 * t, -t}, -6.0 * t);
  HostTensor E = random_tensor(s, 88, 0.f, 1.f);
  auto r = test::run_op({d, K, E}, [](Graph& g, const std::vector<Tensor>& in) {
    Tensor nrm = hmp::normals_from_depth(g, in[0], in[1]);
    Tensor kap = hmp::edge_affinity(g, in[2], 1.0f);
    return ops::add(g, hmp::depth_normal_smoothness(g, in[0], nrm, in[1], kap), hmp::normal_smoothness(g, nrm, kap));
  });
  // Depths ~6 m: the plane through each pixel predicts its neighbours to float rounding.
  for (float v : r.output) EXPECT_NEAR(v, 0.0f, 1e-4f);
}

std::function<std::vector<double>(const std::vector<std::vector<double>>&)> nsmooth_ref(const Shape& s) {
  return [=](const std::vector<std::vector<double>>& in) {
    return ref::motion_smoothness<double>(in[0], in[1], {}, dim(s, 0), 3, dim(s, 2), dim(s, 3), false);
  };
}

TEST(NormalSmoothness, ForwardAndBackwardMatchReference) {
  for (const auto& s : {Shape{2, 1, 7, 9}, Shape{1, 1, 4, 8}}) {
    HostTensor nrm = random_normals(s, 89), kap = random_tensor(Shape{s[0], 2, s[2], s[3]}, 90, 0.f, 1.f);
    HostTensor dy = random_tensor(s, 91);
    auto r = test::run_op({nrm, kap}, [](Graph& g, const std::vector<Tensor>& in) { return hmp::normal_smoothness(g, in[0], in[1]); },
                          &dy.data);
    auto fn = nsmooth_ref(s);
    const std::string what = "normal_smoothness " + s.str();
    test::expect_close(r.output, fn({test::to_double(nrm.data), test::to_double(kap.data)}), 1e-6, 1e-5, what);
    for (size_t which = 0; which < 2; ++which)
      test::expect_close(r.grads[which], test::finite_difference(fn, {nrm, kap}, which, dy.data), 1e-6, 1e-5,
                         what + " d/input" + std::to_string(which));
  }
}

// L_dne of one view as one scalar (depth + normal + edge terms) in double.
double dne_ref(const std::vector<double>& D, const std::vector<double>& K, const std::vector<double>& E, int N, int H,
               int W, double alpha) {
  auto nrm = ref::normals_from_depth<double>(D, K, N, H, W);
  auto kap = ref::edge_affinity<double>(E, N, H, W, alpha, 0);
  auto ld = ref::depth_normal_smoothness<double>(D, nrm, K, kap, N, H, W);
  auto ln = ref::motion_smoothness<double>(nrm, kap, {}, N, 3, H, W, false);
  auto le = ref::neg_log_one_minus<double>(E, double(hmp::kNegLogMax));
  double s = 0;
  for (size_t i = 0; i < ld.size(); ++i) s += (ld[i] + ln[i] + le[i]) / double(ld.size());
  return s;
}

TEST(DneLosses, TermsAndGradientsMatchReference) {
  const Shape s{2, 1, 5, 6};
  HostTensor d = random_tensor(s, 92, 3.f, 5.f), K = intrinsics(s), E = random_tensor(s, 93, 0.f, 0.9f);
  std::vector<float> dy = {1.0f};
  const float alpha = 2.0f;
  auto r = test::run_op({d, K, E}, [&](Graph& g, const std::vector<Tensor>& in) {
    hmp::DneTerms t = hmp::dne_losses(g, in[0], in[1], in[2], alpha);
    return ops::add(g, ops::add(g, t.depth, t.normal), t.edge);
  }, &dy, {true, false, true});
  auto fn = [&](const std::vector<std::vector<double>>& in) {
    return std::vector<double>{dne_ref(in[0], in[1], in[2], 2, 5, 6, double(alpha))};
  };
  test::expect_close(r.output, fn({test::to_double(d.data), test::to_double(K.data), test::to_double(E.data)}), 1e-5,
                     1e-5, "L_dne");
  // Through normals_from_depth (twice), the ASAP term, kappa and the BCE term.
  test::expect_close(r.grads[0], test::finite_difference(fn, {d, K, E}, 0, dy), 1e-6, 2e-4, "dL_dne/dD");
  test::expect_close(r.grads[2], test::finite_difference(fn, {d, K, E}, 2, dy), 1e-6, 1e-4, "dL_dne/dE");
}

TEST(Normals, ReplaysAreBitwiseIdentical) {
  const Shape s{2, 1, 12, 16};
  HostTensor d = random_tensor(s, 94, 2.f, 8.f), K = intrinsics(s), E = random_tensor(s, 95, 0.f, 1.f);
  std::vector<float> dy = {1.0f};
  test::expect_bitwise_replay({d, K, E}, [](Graph& g, const std::vector<Tensor>& in) {
    hmp::DneTerms t = hmp::dne_losses(g, in[0], in[1], in[2], 1.0f);
    return ops::add(g, ops::add(g, t.depth, t.normal), t.edge);
  }, &dy, "dne_losses");
}

// L_dne (normals, the ASAP term, kappa, normal smoothness and their gradients) through texel
// buffers (lavapipe's default) and storage buffers: the same bits.
TEST(Normals, TexelAndStorageBufferPathsAgreeBitwise) {
  if (!test::supports_variant(KernelVariant::Lanes8)) GTEST_SKIP() << "no lanes8 on this device";
  const Shape s{2, 1, 12, 16};
  HostTensor d = random_tensor(s, 96, 2.f, 8.f), K = intrinsics(s), E = random_tensor(s, 97, 0.f, 1.f);
  std::vector<float> dy = {1.0f};
  auto dne = [](Graph& g, const std::vector<Tensor>& in) {
    hmp::DneTerms t = hmp::dne_losses(g, in[0], in[1], in[2], 1.0f);
    return ops::add(g, ops::add(g, t.depth, t.normal), t.edge);
  };
  for (const char* k : {"normals_bwd_texel", "depth_normal_bwd_texel", "edge_affinity_bwd_texel",
                        "motion_smoothness_bwd_motion_texel"})
    test::expect_texel_inputs_agree({d, K, E}, dne, &dy, k, true, std::string("dne_losses: ") + k);
}

void expect_rejected(const std::function<void()>& call, const std::vector<std::string>& words) {
  try {
    call();
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    for (const auto& w : words) EXPECT_NE(std::string(e.what()).find(w), std::string::npos) << e.what() << " lacks " << w;
  }
}

TEST(Normals, BadInputsThrowAndRecordNothing) {
  Graph g(test::ctx());
  Tensor d = g.input(Shape{2, 1, 8, 8}, "d"), K = g.input(Shape{2, 4}, "K"), K3 = g.input(Shape{2, 3}, "K3");
  Tensor d3 = g.input(Shape{2, 3, 8, 8}, "d3"), n = g.input(Shape{2, 3, 8, 8}, "n"), n_bad = g.input(Shape{2, 3, 8, 7}, "n_bad");
  Tensor kap = g.input(Shape{2, 2, 8, 8}, "kap"), kap_bad = g.input(Shape{1, 2, 8, 8}, "kap_bad");
  Tensor line = g.input(Shape{2, 1, 1, 8}, "line"), E = g.input(Shape{2, 1, 8, 9}, "E");
  const size_t before = g.rec().command_count();
  expect_rejected([&] { hmp::normals_from_depth(g, d, K3); }, {"normals_from_depth", "[2, 3]"});
  expect_rejected([&] { hmp::normals_from_depth(g, d3, K); }, {"normals_from_depth", "[2, 3, 8, 8]"});
  expect_rejected([&] { hmp::normals_from_depth(g, line, K); }, {"normals_from_depth", "[2, 1, 1, 8]"});
  expect_rejected([&] { hmp::depth_normal_smoothness(g, d, n_bad, K, kap); },
                  {"depth_normal_smoothness", "[2, 3, 8, 7]", "[2, 1, 8, 8]"});
  expect_rejected([&] { hmp::depth_normal_smoothness(g, d, n, K, kap_bad); },
                  {"depth_normal_smoothness", "[1, 2, 8, 8]", "[2, 1, 8, 8]"});
  expect_rejected([&] { hmp::normal_smoothness(g, n, kap_bad); }, {"normal_smoothness", "[1, 2, 8, 8]", "[2, 3, 8, 8]"});
  expect_rejected([&] { hmp::dne_losses(g, d, K, E, 1.0f); }, {"dne_losses", "[2, 1, 8, 8]", "[2, 1, 8, 9]"});
  EXPECT_EQ(g.rec().command_count(), before);
  EXPECT_FALSE(g.rec().poisoned());
}

}  // namespace
}  // namespace epc
