#pragma once
// MotionNet (EPC sec. 4.1): the PoseCNN of SfMLearner (Zhou et al. 2017): 7 stride-2 convs on
// the target and source frames stacked along channels, a 1x1 conv to 6 numbers per source,
// the spatial mean, the translation scaled by translation_scale and the rotation by 0.01 ->
// (tx, ty, tz, rx, ry, rz) per source (SfMLearner scales both by 0.01; docs/nets.md says why
// metric training needs a larger translation scale). A mirror decoder
// of transposed convs with skip connections to the encoder predicts the moving-object mask
// S (sigmoid, one channel per source) at 4 scales.
#include <array>
#include <string>
#include <vector>

#include "nets/layers.hpp"

namespace epc::nets {

struct MotionNetConfig {
  double width = 1.0;
  int64_t height = 256, width_px = 832;  // multiples of 32
  int sources = 2;                        // frames t-1 and t+1
  bool mask = true;                       // build the mask decoder
  float translation_scale = 0.01f;        // metres per unit of the pose conv's translation outputs
  int translation_search = 0;             // pair_forward's translation-length candidates (0: off)
  bool batch_norm = true;                 // false: biases instead, the inference form (nets/fold.hpp)
};

struct MotionOutput {
  std::vector<Tensor> pose;  // per source: [N,6] (tx, ty, tz, rx, ry, rz), target -> source
  std::vector<Tensor> mask;  // 4 scales, scale 0 = input resolution: [N, sources, h, w]
};

// Sources go in time order, t-1 before t+1 (training, summary and inference alike); the HMP
// pairs the target with t+1, the last.
constexpr size_t kPrevSource = 0;
inline size_t next_source(const MotionNetConfig& c) { return size_t(c.sources - 1); }

// The mask of one source at one scale [N,1,h,w].
Tensor source_mask(Graph& g, const MotionOutput& out, size_t source, size_t scale = 0);

// The mask is sigmoid(logit + kMaskPriorLogit): an untrained head (logits near 0) starts at
// S ~ 0.05, "almost everything is static", the prior L_vis encodes. Without the offset S starts
// near 0.5-0.8 and 100 HMP steps left half the pixels marked as moving (measured on synthetic
// data: mean S 0.51, moving-object pixel accuracy 0.07).
constexpr float kMaskPriorLogit = -3.0f;

class MotionNet {
 public:
  static constexpr int kScales = 4;
  MotionNet(ParameterSet& ps, const MotionNetConfig& config, const std::string& prefix = "motion");

  // target [N,3,H,W], sources: `config.sources` tensors of the same shape.
  MotionOutput forward(Graph& g, const Tensor& target, const std::vector<Tensor>& sources, Mode mode,
                       Trace* trace = nullptr) const;
  int64_t param_count() const;
  const MotionNetConfig& config() const { return config_; }

 private:
  MotionNetConfig config_;
  std::vector<ConvBlock> enc_;
  ConvBlock pose_;
  std::vector<UpconvBlock> up_;
  std::vector<ConvBlock> iconv_, head_;
  std::array<int64_t, 7> ch_{};
};

}  // namespace epc::nets
