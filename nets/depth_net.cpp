#include "nets/depth_net.hpp"

#include "engine/ops/concat.hpp"
#include "engine/ops/elementwise.hpp"
#include "engine/ops/resize.hpp"

namespace epc::nets {
namespace {

constexpr std::array<int64_t, 7> kEncoder{32, 64, 128, 256, 512, 512, 512};
constexpr std::array<int64_t, 7> kDecoder{512, 512, 256, 128, 64, 32, 16};  // deepest first
constexpr std::array<int, 7> kKernel{7, 5, 3, 3, 3, 3, 3};

}  // namespace

DepthNet::DepthNet(ParameterSet& ps, const DepthNetConfig& config, const std::string& prefix) : config_(config) {
  if (config.height <= 0 || config.width_px <= 0 || config.height % 32 || config.width_px % 32)
    throw Error("DepthNet: input size " + std::to_string(config.width_px) + "x" + std::to_string(config.height) +
                " must be a positive multiple of 32 in both directions");
  if (!(config.width > 0)) throw Error("DepthNet: width multiplier must be > 0");
  if (!(config.min_depth > 0 && config.max_depth > config.min_depth))
    throw Error("DepthNet: need 0 < min_depth < max_depth");
  Scope root(ps, prefix);
  for (int i = 0; i < 7; ++i) {
    enc_ch_[size_t(i)] = scaled(kEncoder[size_t(i)], config.width);
    dec_ch_[size_t(i)] = scaled(kDecoder[size_t(i)], config.width);
  }
  int64_t cin = 3;
  for (int i = 0; i < 7; ++i) {
    const Scope s = root / ("enc" + std::to_string(i + 1));
    const int k = kKernel[size_t(i)];
    enc_a_.emplace_back(s / "a", cin, enc_ch_[size_t(i)], k, 2, 1, config.batch_norm, Act::Relu);
    enc_b_.emplace_back(s / "b", enc_ch_[size_t(i)], enc_ch_[size_t(i)], k, 1, 2, config.batch_norm, Act::Relu);
    cin = enc_ch_[size_t(i)];
  }
  depth_ = make_decoder(root / "dec", 2);
  if (config.edges) edge_ = make_decoder(root / "edge", 1);
}

DepthNet::Decoder DepthNet::make_decoder(const Scope& s, int64_t outputs) const {
  Decoder d;
  int64_t cin = enc_ch_[6];
  for (int i = 0; i < 7; ++i) {  // level 7 - i
    const int level = 7 - i;
    const Scope l = s / ("level" + std::to_string(level));
    const int64_t c = dec_ch_[size_t(i)];
    d.up.emplace_back(l / "up", cin, c, config_.batch_norm, Act::Relu);
    // iconv input: upsampled features + encoder skip (levels 7..2) + upsampled prediction (levels 3..1)
    int64_t in = c + (level >= 2 ? enc_ch_[size_t(level - 2)] : 0) + (level <= 3 ? outputs : 0);
    d.iconv.emplace_back(l / "iconv", in, c, 3, 1, 1, config_.batch_norm, Act::Relu);
    if (level <= 4) d.head.emplace_back(l / "out", c, outputs, 3, 1, 1, false, Act::Sigmoid);
    cin = c;
  }
  return d;
}

void DepthNet::check_input(const Shape& image) const {
  if (image.rank() != 4 || image[1] != 3 || image[2] != config_.height || image[3] != config_.width_px)
    throw Error("DepthNet: input " + image.str() + " does not match the configured [N, 3, " +
                std::to_string(config_.height) + ", " + std::to_string(config_.width_px) + "]");
}

std::vector<Tensor> DepthNet::run_decoder(Graph& g, const Decoder& d, const std::vector<Tensor>& skips, Mode mode,
                                          Trace* trace) const {
  std::vector<Tensor> preds;  // coarse to fine
  Tensor x = skips[6];
  for (int i = 0; i < 7; ++i) {
    const int level = 7 - i;
    // The size this level works at: that of encoder level `level - 1`, or the input.
    const Tensor& ref = level >= 2 ? skips[size_t(level - 2)] : Tensor();
    const int64_t h = level >= 2 ? ref.shape()[2] : config_.height, w = level >= 2 ? ref.shape()[3] : config_.width_px;
    Tensor up = match_size(g, d.up[size_t(i)](g, x, mode, trace), h, w);
    std::vector<Tensor> parts{up};
    if (level >= 2) parts.push_back(ref);
    if (level <= 3) parts.push_back(ops::resize_bilinear(g, preds.back(), h, w));
    x = d.iconv[size_t(i)](g, ops::concat_channels(g, parts), mode, trace);
    if (level <= 4) preds.push_back(d.head[size_t(4 - level)](g, x, mode, trace));
  }
  return {preds.rbegin(), preds.rend()};  // fine to coarse
}

DepthOutput DepthNet::forward(Graph& g, const Tensor& image, Mode mode, Trace* trace) const {
  check_input(image.shape());
  std::vector<Tensor> skips;
  Tensor x = image;
  for (size_t i = 0; i < 7; ++i) {
    x = enc_b_[i](g, enc_a_[i](g, x, mode, trace), mode, trace);
    skips.push_back(x);
  }
  DepthOutput out;
  const float min_disp = 1.0f / config_.max_depth, max_disp = 1.0f / config_.min_depth;
  for (const Tensor& s : run_decoder(g, depth_, skips, mode, trace))
    out.depth.push_back(ops::reciprocal(g, ops::affine(g, s, max_disp - min_disp, min_disp)));
  if (config_.edges) out.edges = run_decoder(g, edge_, skips, mode, trace);
  return out;
}

int64_t DepthNet::param_count() const {
  int64_t n = 0;
  for (const auto& b : enc_a_) n += b.param_count();
  for (const auto& b : enc_b_) n += b.param_count();
  for (const Decoder* d : {&depth_, &edge_}) {
    for (const auto& b : d->up) n += b.param_count();
    for (const auto& b : d->iconv) n += b.param_count();
    for (const auto& b : d->head) n += b.param_count();
  }
  return n;
}

}  // namespace epc::nets
