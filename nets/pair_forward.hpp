#pragma once
// The model's forward on a frame pair (I_t, I_t+1), written once for training, the training
// summary and inference: FlowNet F_t->t+1 (and F_t+1->t), MotionNet's camera motion T_t->t+1
// and mask S of source t+1, and the holistic 3-D motion parse (hmp/motion_parser.hpp) of the
// given depths D_t, D_t+1. Depths come from the caller: training runs DepthNet on both frames
// as one batch with its edges, inference runs it once per frame and reuses the result.
#include <utility>

#include "engine/graph.hpp"
#include "hmp/motion_parser.hpp"
#include "nets/flow_net.hpp"
#include "nets/motion_net.hpp"

namespace epc::nets {

struct PairInputs {
  Tensor target, next;  // I_t, I_t+1 [N,3,H,W]
  Tensor prev;          // I_t-1, MotionNet's first source when it has two
  // Both flow directions as one FlowNet batch of 2N: [I_t; I_t+1] and [I_t+1; I_t] (target
  // and next may be views of pair_ts). Undefined pair_st: only F_t->t+1, from target and next.
  Tensor pair_ts, pair_st;
  Tensor depth_t, depth_next;  // D_t, D_t+1 [N,1,H,W]
  Tensor K;                    // [N,4] at the input size
};

struct PairOptions {
  Mode mode = Mode::Infer;  // MotionNet with batch statistics (Train) or the running ones
  bool rigid_error = false;   // also the rigid-warp error (summary and inference)
};

struct PairOutputs {
  Tensor flow_ts, flow_st;  // F_t->t+1, F_t+1->t [N,2,H,W] (flow_st undefined without pair_st)
  MotionOutput motion;      // every source's pose and every scale of the mask
  Tensor transform;         // T_t->t+1 [N,4,4] (its length searched with MotionNetConfig::translation_search)
  Tensor mask;              // S of source t+1 at the input size [N,1,H,W]; undefined without a mask decoder
  hmp::MotionParse parse;   // V is undefined without F_t+1->t
  // Mean over channels of |I_t - I_t+1 warped by (D_t, T_t->t+1)| [N,1,H,W] (options.rigid_error).
  Tensor rigid_error;
};

// F_t->t+1 and F_t+1->t as one FlowNet batch: pair_ts = [I_t; I_t+1], pair_st = [I_t+1; I_t].
std::pair<Tensor, Tensor> flows_both_ways(Graph& g, const FlowNet& flow, const Tensor& pair_ts, const Tensor& pair_st);

PairOutputs pair_forward(Graph& g, const FlowNet& flow, const MotionNet& motion, const PairInputs& in,
                         const PairOptions& options = {});

}  // namespace epc::nets
