// hmp::ssim_loss_map and hmp::photometric_map: forward vs the CPU reference (odd sizes,
// batch > 1, the vec4 path W % 4 == 0, the smallest image 2x2), backward vs central finite
// differences of the double reference, identities, bitwise replay and bad inputs.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "engine/error.hpp"
#include "engine/ops/elementwise.hpp"
#include "hmp/photometric.hpp"
#include "tests/reference/photometric_ref.hpp"
#include "tests/support/kernel_variants.hpp"
#include "tests/support/op_harness.hpp"
#include "tests/support/test_env.hpp"

namespace epc {
namespace {

using test::HostTensor;
using test::random_tensor;

// Odd sizes with batch and channels > 1, a vec4-aligned width, a single channel, the 2x2
// minimum, and heights over one 8-row block of the kernels (a full and a partial block).
const Shape kShapes[] = {Shape{2, 3, 7, 9},  Shape{1, 3, 6, 8},  Shape{3, 1, 5, 13},
                         Shape{2, 2, 2, 2},  Shape{1, 3, 3, 4},  Shape{1, 2, 19, 8}};

int dim(const Shape& s, int i) { return int(s[size_t(i)]); }

std::vector<double> ssim_ref(const std::vector<std::vector<double>>& in, const Shape& s) {
  return ref::ssim_loss_map<double>(in[0], in[1], dim(s, 0), dim(s, 1), dim(s, 2), dim(s, 3));
}
std::vector<double> photo_ref(const std::vector<std::vector<double>>& in, const Shape& s, double beta) {
  return ref::photometric_map<double>(in[0], in[1], dim(s, 0), dim(s, 1), dim(s, 2), dim(s, 3), beta);
}

// Images in [0, 1]; y is x plus noise (a realistic synthesised view, SSIM well inside (-1, 1)),
// with |x - y| >= 2e-3 everywhere so that the L1 kink is further than the FD step.
std::pair<HostTensor, HostTensor> image_pair(const Shape& s, uint32_t seed) {
  HostTensor x = random_tensor(s, seed, 0.f, 1.f), n = random_tensor(s, seed + 1, -0.3f, 0.3f);
  HostTensor y = x;
  for (size_t i = 0; i < y.data.size(); ++i) {
    float d = n.data[i];
    if (std::abs(d) < 2e-3f) d = d < 0 ? -2e-3f : 2e-3f;
    y.data[i] = x.data[i] + d;
  }
  return {x, y};
}

TEST(Photometric, SsimForwardMatchesReference) {
  for (const auto& s : kShapes) {
    auto [x, y] = image_pair(s, 11);
    auto r = test::run_op({x, y}, [](Graph& g, const std::vector<Tensor>& in) { return hmp::ssim_loss_map(g, in[0], in[1]); });
    EXPECT_EQ(r.shape, s);
    // float32 variances E[x^2] - mu^2 cancel: error ~ eps * E[x^2] ~ 1e-7 against sigma^2 + C2
    // >= ~0.01 in these images, i.e. ~1e-5 relative on SSIM (measured worst 2.1e-6 absolute
    // on values ~0.6); 1e-5 absolute + 1e-5 relative.
    test::expect_close(r.output, ssim_ref({test::to_double(x.data), test::to_double(y.data)}, s), 1e-5, 1e-5,
                       "ssim " + s.str());
  }
}

TEST(Photometric, PhotometricForwardMatchesReference) {
  for (const auto& s : kShapes)
    for (float beta : {0.5f, 0.0f, 2.0f}) {
      auto [x, y] = image_pair(s, 12);
      auto r = test::run_op({x, y}, [&](Graph& g, const std::vector<Tensor>& in) {
        return hmp::photometric_map(g, in[0], in[1], beta);
      });
      EXPECT_EQ(r.shape, (Shape{s[0], 1, s[2], s[3]}));
      test::expect_close(r.output, photo_ref({test::to_double(x.data), test::to_double(y.data)}, s, beta), 1e-5, 1e-5,
                         "photometric beta " + std::to_string(beta) + " " + s.str());
    }
}

TEST(Photometric, BackwardMatchesFiniteDifferences) {
  for (const auto& s : {Shape{2, 3, 7, 9}, Shape{1, 2, 4, 8}, Shape{1, 1, 2, 3}, Shape{1, 1, 10, 5}})
    for (bool photometric : {false, true}) {
      auto [x, y] = image_pair(s, 13);
      const Shape out = photometric ? Shape{s[0], 1, s[2], s[3]} : s;
      HostTensor dy = random_tensor(out, 14);
      auto op = [&](Graph& g, const std::vector<Tensor>& in) {
        return photometric ? hmp::photometric_map(g, in[0], in[1], 0.5f) : hmp::ssim_loss_map(g, in[0], in[1]);
      };
      auto r = test::run_op({x, y}, op, &dy.data);
      auto ref_fn = [&](const std::vector<std::vector<double>>& in) {
        return photometric ? photo_ref(in, s, 0.5) : ssim_ref(in, s);
      };
      const std::string what = std::string(photometric ? "photometric " : "ssim ") + s.str();
      // Gradients are sums of 27 float32 products carrying the same variance cancellation as the
      // forward (~1e-5 relative); the double central difference (h = 1e-5) is exact to ~1e-8.
      // Measured worst: 9e-6 absolute on gradients up to 2; 5e-5 absolute + 1e-4 relative.
      for (size_t which = 0; which < 2; ++which)
        test::expect_close(r.grads[which], test::finite_difference(ref_fn, {x, y}, which, dy.data), 5e-5, 1e-4,
                           what + (which ? " d/dy" : " d/dx"));
    }
}

TEST(Photometric, IdenticalImagesGiveZeroLossAndGradient) {
  for (const auto& s : {Shape{2, 3, 7, 9}, Shape{1, 3, 4, 8}}) {
    HostTensor x = random_tensor(s, 15, 0.f, 1.f);
    HostTensor dy = random_tensor(s, 16);
    auto r = test::run_op({x, x}, [](Graph& g, const std::vector<Tensor>& in) { return hmp::ssim_loss_map(g, in[0], in[1]); },
                          &dy.data);
    // SSIM(x, x) = 1 up to float rounding of two identically computed products.
    for (float v : r.output) EXPECT_NEAR(v, 0.0f, 1e-6f);
    // x == y is SSIM's maximum: the gradient vanishes (up to rounding: |grad| <= 1e-4).
    for (size_t which = 0; which < 2; ++which)
      for (float v : r.grads[which]) EXPECT_NEAR(v, 0.0f, 1e-4f);
    HostTensor c{s, std::vector<float>(size_t(s.numel()), 0.37f)};
    auto rc = test::run_op({c, c}, [](Graph& g, const std::vector<Tensor>& in) { return hmp::photometric_map(g, in[0], in[1]); });
    // Constant images: loss 0 up to FMA-contraction rounding of A = 2 mu mu + C1 vs mu^2 + mu^2 + C1.
    for (float v : rc.output) EXPECT_NEAR(v, 0.0f, 1e-6f);
  }
}

TEST(Photometric, SymmetryAndGradientsFromBothInputsAccumulate) {
  const Shape s{1, 3, 5, 6};
  auto [x, y] = image_pair(s, 17);
  HostTensor dy = random_tensor(s, 18);
  auto ssim = [](Graph& g, const std::vector<Tensor>& in) { return hmp::ssim_loss_map(g, in[0], in[1]); };
  // SSIM is symmetric: d/dx of ssim(x, y) is d/dy of ssim(y, x) (up to float ordering).
  auto both = test::run_op({x, y}, ssim, &dy.data), swapped = test::run_op({y, x}, ssim, &dy.data);
  test::expect_close(both.grads[0], test::to_double(swapped.grads[1]), 1e-6, 1e-4, "symmetry of d/dx and d/dy");
  // f(x) = photometric(x, 0.6 x + 0.2): both gradient writes land in x (the first writes, the
  // second adds), checked against the finite difference of the composite.
  auto fn = [&](const std::vector<std::vector<double>>& in) {
    std::vector<double> t = in[0];
    for (double& v : t) v = 0.6 * v + 0.2;
    return photo_ref({in[0], t}, s, 0.5);
  };
  HostTensor dyp = random_tensor(Shape{1, 1, 5, 6}, 22);
  auto r = test::run_op({x}, [](Graph& g, const std::vector<Tensor>& in) {
    return hmp::photometric_map(g, in[0], ops::affine(g, in[0], 0.6f, 0.2f), 0.5f);
  }, &dyp.data);
  test::expect_close(r.grads[0], test::finite_difference(fn, {x}, 0, dyp.data), 5e-5, 1e-4, "photometric(x, a x + b)");
}

TEST(Photometric, ReplaysAreBitwiseIdentical) {
  const Shape s{2, 3, 9, 12};
  auto [x, y] = image_pair(s, 19);
  HostTensor dy = random_tensor(Shape{2, 1, 9, 12}, 20);
  test::expect_bitwise_replay({x, y}, [](Graph& g, const std::vector<Tensor>& in) { return hmp::photometric_map(g, in[0], in[1]); },
                              &dy.data, "photometric_map");
  HostTensor dy3 = random_tensor(s, 21);
  test::expect_bitwise_replay({x, y}, [](Graph& g, const std::vector<Tensor>& in) { return hmp::ssim_loss_map(g, in[0], in[1]); },
                              &dy3.data, "ssim_loss_map");
}

// The texel-buffer kernels (lavapipe's default) and their storage-buffer twins give the same
// bits: forward, both input gradients, both maps, on vec4 rows, on an odd width (scalar loads,
// reflected borders) and on a shape that no RGBA32F view covers (195 floats: it falls back).
TEST(Photometric, TexelAndStorageBufferPathsAgreeBitwise) {
  if (!test::supports_variant(KernelVariant::Lanes8)) GTEST_SKIP() << "no lanes8 on this device";
  for (const Shape& s : {Shape{1, 3, 6, 8}, Shape{2, 2, 5, 9}, Shape{3, 1, 5, 13}}) {
    auto [x, y] = image_pair(s, 23);
    HostTensor dy = random_tensor(Shape{s[0], 1, s[2], s[3]}, 24), dy3 = random_tensor(s, 25);
    const bool fits = s.numel() % 4 == 0;
    test::expect_texel_inputs_agree(  // its backward also reads dy, [N,1,H,W]
        {x, y}, [](Graph& g, const std::vector<Tensor>& in) { return hmp::photometric_map(g, in[0], in[1]); },
        &dy.data, "ssim_bwd_texel", fits && dy.data.size() % 4 == 0, "photometric_map " + s.str());
    test::expect_texel_inputs_agree(
        {x, y}, [](Graph& g, const std::vector<Tensor>& in) { return hmp::ssim_loss_map(g, in[0], in[1]); },
        &dy3.data, "ssim_texel", fits, "ssim_loss_map " + s.str());
  }
}

void expect_rejected(const std::function<void()>& call, const std::vector<std::string>& words) {
  try {
    call();
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    for (const auto& w : words) EXPECT_NE(std::string(e.what()).find(w), std::string::npos) << e.what() << " lacks " << w;
  }
}

TEST(Photometric, BadInputsThrowAndRecordNothing) {
  Graph g(test::ctx());
  Tensor a = g.input(Shape{2, 3, 8, 8}, "a"), b = g.input(Shape{2, 3, 8, 9}, "b");
  Tensor c = g.input(Shape{3, 8, 8}, "c"), tiny = g.input(Shape{1, 3, 1, 8}, "tiny");
  const size_t before = g.rec().command_count();
  expect_rejected([&] { hmp::ssim_loss_map(g, a, b); }, {"ssim_loss_map", "[2, 3, 8, 8]", "[2, 3, 8, 9]"});
  expect_rejected([&] { hmp::photometric_map(g, a, b); }, {"photometric_map", "[2, 3, 8, 8]", "[2, 3, 8, 9]"});
  expect_rejected([&] { hmp::ssim_loss_map(g, c, c); }, {"ssim_loss_map", "[3, 8, 8]", "rank 4"});
  expect_rejected([&] { hmp::ssim_loss_map(g, tiny, tiny); }, {"ssim_loss_map", "[1, 3, 1, 8]"});
  expect_rejected([&] { hmp::photometric_map(g, a, a, -1.0f); }, {"photometric_map", "beta"});
  EXPECT_THROW(hmp::ssim_loss_map(g, Tensor(), a), Error);
  EXPECT_EQ(g.rec().command_count(), before);
  EXPECT_FALSE(g.rec().poisoned());
}

}  // namespace
}  // namespace epc
