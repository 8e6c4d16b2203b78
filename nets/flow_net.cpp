#include "nets/flow_net.hpp"

#include "engine/ops/concat.hpp"
#include "engine/ops/correlation.hpp"
#include "engine/ops/elementwise.hpp"
#include "engine/ops/resize.hpp"
#include "engine/ops/warp.hpp"

namespace epc::nets {
namespace {

constexpr std::array<int64_t, 6> kPyramid{16, 32, 64, 96, 128, 196};
constexpr std::array<int64_t, 5> kDense{128, 128, 96, 64, 32};
constexpr std::array<int, 6> kContextDilation{1, 2, 4, 8, 16, 1};
constexpr std::array<int64_t, 6> kContext{128, 128, 128, 96, 64, 32};
constexpr float kFlowScale = 20.0f;  // PWC-Net predicts flow / 20

}  // namespace

FlowNet::FlowNet(ParameterSet& ps, const FlowNetConfig& config, const std::string& prefix) : config_(config) {
  if (config.height <= 0 || config.width_px <= 0 || config.height % 64 || config.width_px % 64)
    throw Error("FlowNet: input size " + std::to_string(config.width_px) + "x" + std::to_string(config.height) +
                " must be a positive multiple of 64 in both directions");
  if (config.max_displacement < 1) throw Error("FlowNet: max_displacement must be >= 1");
  if (!(config.width > 0)) throw Error("FlowNet: width multiplier must be > 0");
  Scope root(ps, prefix);
  int64_t cin = 3;
  for (size_t l = 0; l < 6; ++l) {
    ch_[l] = scaled(kPyramid[l], config.width);
    const Scope s = root / ("pyr" + std::to_string(l + 1));
    pyr_.push_back({ConvBlock(s / "a", cin, ch_[l], 3, 2, 1, false, Act::LeakyRelu),
                    ConvBlock(s / "b", ch_[l], ch_[l], 3, 1, 1, false, Act::LeakyRelu)});
    cin = ch_[l];
  }
  const int64_t corr = int64_t(2 * config.max_displacement + 1) * (2 * config.max_displacement + 1);
  for (int level = 6; level >= 2; --level) {
    const Scope s = root / ("est" + std::to_string(level));
    // Level 6 sees only the cost volume; below it also the features, upsampled flow and feature.
    int64_t in = level == 6 ? corr : corr + ch_[size_t(level - 1)] + 4;
    Level lv;
    for (size_t k = 0; k < 5; ++k) {
      const int64_t c = scaled(kDense[k], config.width);
      lv.dense.emplace_back(s / ("conv" + std::to_string(k)), in, c, 3, 1, 1, false, Act::LeakyRelu);
      in += c;
    }
    lv.predict = ConvBlock(s / "predict", in, 2, 3, 1, 1, false, Act::None);
    if (level > 2) {
      lv.up_flow = UpconvBlock(s / "up_flow", 2, 2, false, Act::None);
      lv.up_feat = UpconvBlock(s / "up_feat", in, 2, false, Act::None);
    } else {
      int64_t c_in = in;
      for (size_t k = 0; k < 6; ++k) {
        const int64_t c = scaled(kContext[k], config.width);
        context_.emplace_back(root / ("context" + std::to_string(k)), c_in, c, 3, 1, kContextDilation[k], false,
                              Act::LeakyRelu);
        c_in = c;
      }
      context_.emplace_back(root / "context_predict", c_in, 2, 3, 1, 1, false, Act::None);
    }
    est_.push_back(std::move(lv));
  }
}

// PWC-Net has no batch norm: its blocks run the same in either Mode.
std::vector<Tensor> FlowNet::pyramid(Graph& g, const Tensor& image, Trace* trace) const {
  std::vector<Tensor> feats;
  Tensor x = image;
  for (const auto& level : pyr_) {
    for (const ConvBlock& b : level) x = b(g, x, Mode::Infer, trace);
    feats.push_back(x);
  }
  return feats;
}

FlowOutput FlowNet::forward(Graph& g, const Tensor& image1, const Tensor& image2, Trace* trace) const {
  const Shape want{image1.shape()[0], 3, config_.height, config_.width_px};
  if (image1.shape() != want || image2.shape() != want)
    throw Error("FlowNet: images " + image1.shape().str() + " and " + image2.shape().str() +
                " must both be the configured " + want.str());
  const std::vector<Tensor> f1 = pyramid(g, image1, trace), f2 = pyramid(g, image2, trace);
  Tensor up_flow, up_feat, x;
  std::vector<Tensor> raw;  // predictions (flow / 20), level 6 first
  for (int level = 6, i = 0; level >= 2; --level, ++i) {
    const Level& lv = est_[size_t(i)];
    const Tensor& a = f1[size_t(level - 1)];
    Tensor b = f2[size_t(level - 1)];
    if (level < 6) b = ops::flow_warp(g, b, ops::scale(g, up_flow, kFlowScale / float(1 << level)));
    Tensor corr = ops::leaky_relu(g, ops::correlation(g, a, b, config_.max_displacement), 0.1f);
    x = level == 6 ? corr : ops::concat_channels(g, {corr, a, up_flow, up_feat});
    for (const ConvBlock& c : lv.dense) x = ops::concat_channels(g, {c(g, x, Mode::Infer, trace), x});
    Tensor flow = lv.predict(g, x, Mode::Infer, trace);
    if (level == 2) {
      Tensor c = x;
      for (const ConvBlock& b2 : context_) c = b2(g, c, Mode::Infer, trace);
      flow = ops::add(g, flow, c);
    } else {
      up_flow = lv.up_flow(g, flow, Mode::Infer, trace);
      up_feat = lv.up_feat(g, x, Mode::Infer, trace);
    }
    raw.push_back(flow);
  }
  FlowOutput out;
  for (int level = 2; level <= 6; ++level)
    out.levels.push_back(ops::scale(g, raw[size_t(6 - level)], kFlowScale / float(1 << level)));
  out.full = ops::scale(g, ops::resize_bilinear(g, out.levels[0], config_.height, config_.width_px), 4.0f);
  return out;
}

int64_t FlowNet::param_count() const {
  int64_t n = 0;
  for (const auto& level : pyr_)
    for (const auto& b : level) n += b.param_count();
  for (const auto& lv : est_) {
    for (const auto& b : lv.dense) n += b.param_count();
    n += lv.predict.param_count();
    if (lv.up_flow.weight.defined()) n += lv.up_flow.param_count() + lv.up_feat.param_count();
  }
  for (const auto& b : context_) n += b.param_count();
  return n;
}

}  // namespace epc::nets
