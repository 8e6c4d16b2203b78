#pragma once
// The two inference graphs, each recorded once at the inference size and batch and replayed
// for every batch of frames (set_input, run, read):
//   DepthGraph: image t -> depth D_t (DepthNet, left-view channel of the finest scale);
//   PairGraph:  (t-1, t, t+1, D_t, D_t+1, K) -> F_t->t+1 (FlowNet), T_t->t+1 and the mask S
//               (MotionNet), the motion parse (M_d, D_t+1 warped into t; not the visibility,
//               which would need F_t+1->t too) and the rigid-warp error.
// A batch shorter than the recorded one is padded with copies of its last frame, whose
// results are dropped.
#include <cstddef>
#include <memory>
#include <vector>

#include "data/calibration.hpp"
#include "engine/graph.hpp"
#include "engine/parameters.hpp"
#include "data/maps.hpp"
#include "infer/trajectory.hpp"
#include "nets/model.hpp"

namespace epc::infer {

// A network-size planar RGB image [3][H][W] in [0, 1].
using NetImage = std::vector<float>;

// Inference needs no gradients: marks every parameter of the model as not requiring one, so
// that the ops record no backward work.
void freeze(nets::Model& model);

// The model's networks in their inference form, in a parameter set of their own: DepthNet
// without the edge decoder (EPC's E map only serves the training losses; it is about a third
// of DepthNet's work) and MotionNet, both with batch norm folded into their convolutions
// (nets/fold.hpp: one dispatch per layer instead of three); FlowNet, which has no batch norm,
// is the model's. Outputs equal the model's up to float rounding.
class InferenceNets {
 public:
  InferenceNets(Context& ctx, const nets::Model& model);
  const nets::ModelConfig& config() const { return model_.config(); }
  const nets::DepthNet& depth() const { return *depth_; }
  const nets::MotionNet& motion() const { return *motion_; }
  const nets::FlowNet& flow() const { return model_.flow(); }

 private:
  const nets::Model& model_;
  ParameterSet params_;
  std::unique_ptr<nets::DepthNet> depth_;
  std::unique_ptr<nets::MotionNet> motion_;
};

class DepthGraph {
 public:
  DepthGraph(Context& ctx, const InferenceNets& nets, int batch, GraphOptions options = {});
  int batch() const { return batch_; }
  // Per-op times of the last replay (with options.profile).
  std::vector<OpProfile> profile() const { return graph_.profile(); }
  // 1..batch images -> their depths [1,H,W] (metres).
  std::vector<data::Map> run(const std::vector<const NetImage*>& images);
  size_t replays() const { return replays_; }

 private:
  Graph graph_;
  int batch_, width_, height_;
  Tensor image_, depth_;
  std::vector<float> staging_;
  size_t replays_ = 0;
};

struct PairFrame {
  const NetImage* image_t = nullptr;
  const NetImage* image_next = nullptr;
  const NetImage* image_prev = nullptr;  // MotionNet's t-1 source (used when the model has 2 sources)
  const data::Map* depth_t = nullptr;
  const data::Map* depth_next = nullptr;
  data::Intrinsics k;  // at the network size
};

struct PairResult {
  Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();  // T_t->t+1 (X_t+1 = R X_t + t)
  data::Map flow;                // F_t->t+1 [2,H,W], pixels
  data::Map mask;                // S of source t+1 [1,H,W]; empty without the mask decoder
  data::Map object_motion;       // M_d [3,H,W], metres
  data::Map depth_next_warped;   // D_t+1(p + F_t->t+1(p)) [1,H,W]; 0 where p + F leaves the image
  data::Map rigid_error;         // mean over channels of |I_t - I_t+1 warped by D_t and T| [1,H,W]
};

class PairGraph {
 public:
  PairGraph(Context& ctx, const InferenceNets& nets, int batch, GraphOptions options = {});
  int batch() const { return batch_; }
  std::vector<OpProfile> profile() const { return graph_.profile(); }
  std::vector<PairResult> run(const std::vector<PairFrame>& frames);
  size_t replays() const { return replays_; }

 private:
  Graph graph_;
  int batch_, width_, height_;
  bool two_sources_, has_mask_;
  Tensor image_t_, image_next_, prev_, depth_t_, depth_next_, intrinsics_;
  Tensor transform_, flow_, mask_, object_, depth_warped_, error_;
  std::vector<float> staging_;
  size_t replays_ = 0;
};

}  // namespace epc::infer
