#pragma once
// DepthNet (EPC sec. 4.1): a DispNet-like encoder-decoder (Mayer et al. 2016, as in SfMLearner)
// with batch norm and ReLU after every conv except the outputs, dilation 2 in the encoder's
// stride-1 convs, decoder kernels of size 4 (transposed convs), 4 output scales with 2
// channels each (left and right view, for stereo training), and a sibling decoder for the
// edge map E (LEGO, Yang et al. 2018). Sigmoid outputs map to depth through a disparity
// range: depth = 1 / (1/max_depth + (1/min_depth - 1/max_depth) * sigmoid).
#include <array>
#include <string>
#include <vector>

#include "nets/layers.hpp"

namespace epc::nets {

struct DepthNetConfig {
  double width = 1.0;            // channel multiplier
  int64_t height = 256, width_px = 832;  // input size: multiples of 32
  float min_depth = 0.1f, max_depth = 100.0f;
  bool edges = true;             // build the edge decoder
  bool batch_norm = true;        // false: biases instead, the inference form (nets/fold.hpp)
};

struct DepthOutput {
  // Scale 0 is the input resolution, scale s is 1/2^s of it; 4 scales.
  std::vector<Tensor> depth;   // [N,2,h,w] metres: channel 0 left view, 1 right view
  std::vector<Tensor> edges;   // [N,1,h,w] in [0, 1] (empty without the edge decoder)
};

class DepthNet {
 public:
  static constexpr int kScales = 4;
  DepthNet(ParameterSet& ps, const DepthNetConfig& config, const std::string& prefix = "depth");

  // image [N,3,H,W] in [0, 1] at the configured size.
  DepthOutput forward(Graph& g, const Tensor& image, Mode mode, Trace* trace = nullptr) const;
  int64_t param_count() const;
  const DepthNetConfig& config() const { return config_; }
  // Throws unless [N,3,H,W] matches the configured size (multiples of 32).
  void check_input(const Shape& image) const;

 private:
  struct Decoder {
    std::vector<UpconvBlock> up;    // 7 levels, deepest first
    std::vector<ConvBlock> iconv;   // 7 levels
    std::vector<ConvBlock> head;    // 4 prediction convs (levels 4..1)
  };
  Decoder make_decoder(const Scope& s, int64_t outputs) const;
  std::vector<Tensor> run_decoder(Graph& g, const Decoder& d, const std::vector<Tensor>& skips, Mode mode,
                                  Trace* trace) const;

  DepthNetConfig config_;
  std::vector<ConvBlock> enc_a_, enc_b_;  // 7 levels: stride-2 conv, then dilated stride-1 conv
  Decoder depth_, edge_;
  std::array<int64_t, 7> enc_ch_{}, dec_ch_{};
};

}  // namespace epc::nets
