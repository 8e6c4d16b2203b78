#include "nets/layers.hpp"

#include <cmath>

#include "engine/ops/elementwise.hpp"
#include "engine/ops/resize.hpp"

namespace epc::nets {
namespace {

constexpr float kLeakySlope = 0.1f;  // PWC-Net's

std::optional<ops::BatchNorm2d> make_bn(const Scope& s, int64_t c, bool enabled) {
  if (!enabled) return std::nullopt;
  Scope bn = s / "bn";
  return ops::BatchNorm2d{bn.param("weight", Shape{c}), bn.param("bias", Shape{c}),
                          bn.state("running_mean", Shape{c}, 0.0f), bn.state("running_var", Shape{c}, 1.0f)};
}

int64_t count(const Tensor& t) { return t.defined() ? t.numel() : 0; }
int64_t count(const std::optional<ops::BatchNorm2d>& bn) { return bn ? bn->gamma.numel() + bn->beta.numel() : 0; }

Tensor finish(Graph& g, Tensor y, const std::optional<ops::BatchNorm2d>& bn, Act act, Mode mode) {
  if (bn && act == Act::Relu) return ops::batch_norm2d(g, y, *bn, mode == Mode::Train, /*relu=*/true);  // one pass
  if (bn) y = ops::batch_norm2d(g, y, *bn, mode == Mode::Train);
  return activate(g, y, act);
}

}  // namespace

Tensor activate(Graph& g, const Tensor& x, Act act) {
  switch (act) {
    case Act::None: return x;
    case Act::Relu: return ops::relu(g, x);
    case Act::LeakyRelu: return ops::leaky_relu(g, x, kLeakySlope);
    case Act::Sigmoid: return ops::sigmoid(g, x);
  }
  return x;
}

int64_t scaled(int64_t channels, double width) {
  return std::max<int64_t>(1, int64_t(std::llround(double(channels) * width)));
}

Tensor match_size(Graph& g, const Tensor& x, int64_t h, int64_t w) {
  if (x.shape()[2] == h && x.shape()[3] == w) return x;
  return ops::resize_nearest(g, x, h, w);
}

ConvBlock::ConvBlock(const Scope& s, int64_t cin, int64_t cout, int k, int stride, int dilation, bool batch_norm,
                     Act a)
    : name(s.prefix()), p(ops::Conv2dParams::square(stride, dilation * (k - 1) / 2, dilation)), act(a) {
  Scope conv = s / "conv";
  weight = conv.param("weight", Shape{cout, cin, k, k});
  if (!batch_norm) bias = conv.param("bias", Shape{cout});
  bn = make_bn(s, cout, batch_norm);
}

Tensor ConvBlock::operator()(Graph& g, const Tensor& x, Mode mode, Trace* trace) const {
  Tensor y;  // without batch norm, (leaky) relus run in the conv's epilogue
  if (!bn && act == Act::LeakyRelu) y = ops::conv2d_leaky_relu(g, x, weight, bias, p, kLeakySlope);
  else if (!bn && act == Act::Relu) y = ops::conv2d_relu(g, x, weight, bias, p);
  else y = finish(g, ops::conv2d(g, x, weight, bias, p), bn, act, mode);
  if (trace) trace->push_back({name, y.shape(), param_count()});
  return y;
}

int64_t ConvBlock::param_count() const { return count(weight) + count(bias) + count(bn); }

UpconvBlock::UpconvBlock(const Scope& s, int64_t cin, int64_t cout, bool batch_norm, Act a) : name(s.prefix()), act(a) {
  Scope up = s / "upconv";
  weight = up.param("weight", Shape{cin, cout, 4, 4});
  if (!batch_norm) bias = up.param("bias", Shape{cout});
  bn = make_bn(s, cout, batch_norm);
}

Tensor UpconvBlock::operator()(Graph& g, const Tensor& x, Mode mode, Trace* trace) const {
  Tensor y = finish(g, ops::conv_transpose2d(g, x, weight, bias, ops::ConvTranspose2dParams::square(2, 1)), bn, act,
                    mode);
  if (trace) trace->push_back({name, y.shape(), param_count()});
  return y;
}

int64_t UpconvBlock::param_count() const { return count(weight) + count(bias) + count(bn); }

}  // namespace epc::nets
