#include "nets/pair_forward.hpp"

#include <tuple>

#include "engine/error.hpp"
#include "engine/ops/concat.hpp"
#include "hmp/geometry.hpp"
#include "hmp/photometric.hpp"
#include "hmp/translation_search.hpp"

namespace epc::nets {

std::pair<Tensor, Tensor> flows_both_ways(Graph& g, const FlowNet& flow, const Tensor& pair_ts, const Tensor& pair_st) {
  const int64_t n = pair_ts.shape()[0] / 2;
  const Tensor both = flow.forward(g, pair_ts, pair_st).full;  // [F_t->t+1; F_t+1->t]
  return {ops::slice_batch(g, both, 0, n), ops::slice_batch(g, both, n, n)};
}

PairOutputs pair_forward(Graph& g, const FlowNet& flow, const MotionNet& motion, const PairInputs& in,
                         const PairOptions& options) {
  const MotionNetConfig& mc = motion.config();
  if (mc.sources == 2 && !in.prev.defined()) throw Error("pair_forward: MotionNet has two sources and prev is undefined");
  PairOutputs out;
  const std::vector<Tensor> sources =
      mc.sources == 2 ? std::vector<Tensor>{in.prev, in.next} : std::vector<Tensor>{in.next};
  out.motion = motion.forward(g, in.target, sources, options.mode);
  if (in.pair_st.defined()) {
    std::tie(out.flow_ts, out.flow_st) = flows_both_ways(g, flow, in.pair_ts, in.pair_st);
  } else {
    out.flow_ts = flow.forward(g, in.target, in.next).full;
  }
  const size_t next = next_source(mc);
  const Tensor pose = hmp::search_translation_scale(g, in.target, in.next, in.depth_t, out.motion.pose[next], in.K,
                                                    mc.translation_search);
  out.transform = hmp::pose_vec2mat(g, pose);
  out.parse = hmp::parse_motion(g, in.depth_t, in.depth_next, out.flow_ts, out.flow_st, out.transform, in.K);
  if (mc.mask) out.mask = source_mask(g, out.motion, next);
  if (options.rigid_error)
    out.rigid_error =
        hmp::photometric_map(g, in.target, hmp::inverse_warp(g, in.next, in.depth_t, out.transform, in.K), 0.0f);
  return out;
}

}  // namespace epc::nets
