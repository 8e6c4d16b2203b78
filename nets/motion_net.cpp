#include "nets/motion_net.hpp"

#include "engine/ops/concat.hpp"
#include "engine/ops/elementwise.hpp"
#include "engine/ops/reduce.hpp"
#include "engine/ops/resize.hpp"

namespace epc::nets {
namespace {

constexpr std::array<int64_t, 7> kEncoder{16, 32, 64, 128, 256, 256, 256};
constexpr std::array<int, 7> kKernel{7, 5, 3, 3, 3, 3, 3};
constexpr float kRotationScale = 0.01f;  // SfMLearner's pose scale

}  // namespace

MotionNet::MotionNet(ParameterSet& ps, const MotionNetConfig& config, const std::string& prefix) : config_(config) {
  if (config.height <= 0 || config.width_px <= 0 || config.height % 32 || config.width_px % 32)
    throw Error("MotionNet: input size " + std::to_string(config.width_px) + "x" + std::to_string(config.height) +
                " must be a positive multiple of 32 in both directions");
  if (config.sources < 1) throw Error("MotionNet: needs at least one source frame");
  if (!(config.width > 0)) throw Error("MotionNet: width multiplier must be > 0");
  Scope root(ps, prefix);
  for (size_t i = 0; i < 7; ++i) ch_[i] = scaled(kEncoder[i], config.width);
  int64_t cin = 3 * (1 + config.sources);
  for (size_t i = 0; i < 7; ++i) {
    enc_.emplace_back(root / ("enc" + std::to_string(i + 1)), cin, ch_[i], kKernel[i], 2, 1, config.batch_norm,
                      Act::Relu);
    cin = ch_[i];
  }
  pose_ = ConvBlock(root / "pose", ch_[6], 6 * config.sources, 1, 1, 1, false, Act::None);
  if (!config.mask) return;
  // Level l (7..1) upsamples to the size of encoder level l-1 (the input for l = 1) and
  // has that level's width (16 * width at the input).
  int64_t up_in = ch_[6];
  for (int level = 7; level >= 1; --level) {
    const Scope s = root / ("mask" + std::to_string(level));
    const int64_t c = level >= 2 ? ch_[size_t(level - 2)] : scaled(16, config.width);
    up_.emplace_back(s / "up", up_in, c, config.batch_norm, Act::Relu);
    const int64_t in = c + (level >= 2 ? ch_[size_t(level - 2)] : 0) + (level <= 3 ? config.sources : 0);
    iconv_.emplace_back(s / "iconv", in, c, 3, 1, 1, config.batch_norm, Act::Relu);
    if (level <= 4) head_.emplace_back(s / "out", c, config.sources, 3, 1, 1, false, Act::None);
    up_in = c;
  }
}

MotionOutput MotionNet::forward(Graph& g, const Tensor& target, const std::vector<Tensor>& sources, Mode mode,
                                Trace* trace) const {
  const Shape want{target.shape()[0], 3, config_.height, config_.width_px};
  if (target.shape() != want)
    throw Error("MotionNet: target " + target.shape().str() + " does not match the configured " + want.str());
  if (int(sources.size()) != config_.sources)
    throw Error("MotionNet: " + std::to_string(sources.size()) + " source frames given, configured for " +
                std::to_string(config_.sources));
  for (const Tensor& s : sources)
    if (s.shape() != want) throw Error("MotionNet: source " + s.shape().str() + " differs from target " + want.str());
  std::vector<Tensor> frames{target};
  frames.insert(frames.end(), sources.begin(), sources.end());
  Tensor x = ops::concat_channels(g, frames);
  std::vector<Tensor> skips;
  for (const ConvBlock& b : enc_) {
    x = b(g, x, mode, trace);
    skips.push_back(x);
  }
  MotionOutput out;
  const int64_t N = target.shape()[0];
  const Tensor raw = ops::mean_spatial(g, pose_(g, skips[6], mode, trace));
  for (int s = 0; s < config_.sources; ++s) {
    const Tensor t = ops::scale(g, ops::slice_channels(g, raw, 6 * s, 3), config_.translation_scale);
    const Tensor r = ops::scale(g, ops::slice_channels(g, raw, 6 * s + 3, 3), kRotationScale);
    out.pose.push_back(ops::reshape(g, ops::concat_channels(g, {t, r}), Shape{N, 6}));
  }
  if (!config_.mask) return out;
  std::vector<Tensor> masks;  // coarse to fine
  for (int level = 7, i = 0; level >= 1; --level, ++i) {
    const int64_t h = level >= 2 ? skips[size_t(level - 2)].shape()[2] : config_.height;
    const int64_t w = level >= 2 ? skips[size_t(level - 2)].shape()[3] : config_.width_px;
    std::vector<Tensor> parts{match_size(g, up_[size_t(i)](g, x, mode, trace), h, w)};
    if (level >= 2) parts.push_back(skips[size_t(level - 2)]);
    if (level <= 3) parts.push_back(ops::resize_bilinear(g, masks.back(), h, w));
    x = iconv_[size_t(i)](g, ops::concat_channels(g, parts), mode, trace);
    if (level <= 4)
      masks.push_back(ops::sigmoid(g, ops::affine(g, head_[size_t(4 - level)](g, x, mode, trace), 1.0f, kMaskPriorLogit)));
  }
  out.mask.assign(masks.rbegin(), masks.rend());
  return out;
}

int64_t MotionNet::param_count() const {
  int64_t n = pose_.param_count();
  for (const auto& b : enc_) n += b.param_count();
  for (const auto& b : up_) n += b.param_count();
  for (const auto& b : iconv_) n += b.param_count();
  for (const auto& b : head_) n += b.param_count();
  return n;
}

Tensor source_mask(Graph& g, const MotionOutput& out, size_t source, size_t scale) {
  return ops::slice_channels(g, out.mask.at(scale), int64_t(source), 1);
}

}  // namespace epc::nets
