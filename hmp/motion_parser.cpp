#include "hmp/motion_parser.hpp"

#include "engine/error.hpp"
#include "engine/ops/concat.hpp"
#include "engine/ops/elementwise.hpp"
#include "engine/ops/warp.hpp"
#include "hmp/geometry.hpp"
#include "hmp/visibility.hpp"

namespace epc::hmp {

// Composed from element-wise ops on [N,1,H,W] planes (9 broadcast products, their sums and
// the translation): a few small dispatches per parse, and autograd for free.
Tensor transform_points(Graph& g, const Tensor& points, const Tensor& transform) {
  detail::check_image("transform_points", "points", points, 3);
  detail::check_transform("transform_points", transform, points, "points");
  const int64_t n = points.shape()[0];
  const Tensor t16 = ops::reshape(g, transform, Shape{n, 16, 1, 1});
  auto entry = [&](int row, int col) { return ops::slice_channels(g, t16, 4 * row + col, 1); };
  const Tensor x[3] = {ops::slice_channels(g, points, 0, 1), ops::slice_channels(g, points, 1, 1),
                       ops::slice_channels(g, points, 2, 1)};
  std::vector<Tensor> rows;
  for (int i = 0; i < 3; ++i) {
    Tensor acc = ops::mul(g, x[0], entry(i, 0));
    acc = ops::add(g, acc, ops::mul(g, x[1], entry(i, 1)));
    acc = ops::add(g, acc, ops::mul(g, x[2], entry(i, 2)));
    rows.push_back(ops::add(g, acc, entry(i, 3)));
  }
  return ops::concat_channels(g, rows);
}

MotionParse parse_motion(Graph& g, const Tensor& depth_t, const Tensor& depth_s, const Tensor& flow_ts,
                         const Tensor& flow_st, const Tensor& transform_ts, const Tensor& intrinsics) {
  const char* op = "parse_motion";
  detail::check_image(op, "depth_t", depth_t, 1);
  detail::check_image(op, "depth_s", depth_s, 1);
  detail::check_image(op, "flow_ts", flow_ts, 2);
  if (flow_st.defined()) detail::check_image(op, "flow_st", flow_st, 2);
  detail::check_same_nhw(op, "depth_t", depth_t, "depth_s", depth_s);
  detail::check_same_nhw(op, "depth_t", depth_t, "flow_ts", flow_ts);
  if (flow_st.defined()) detail::check_same_nhw(op, "depth_t", depth_t, "flow_st", flow_st);
  detail::check_transform(op, transform_ts, depth_t, "depth_t");
  detail::check_intrinsics(op, intrinsics, depth_t, "depth_t");

  MotionParse r;
  r.depth_s_warped = ops::flow_warp(g, depth_s, flow_ts);
  r.points_t = backproject(g, depth_t, intrinsics);
  r.scene_flow = scene_flow_3d(g, depth_t, flow_ts, r.depth_s_warped, intrinsics);
  r.background = ops::sub(g, transform_points(g, r.points_t, transform_ts), r.points_t);
  r.object = ops::sub(g, r.scene_flow, r.background);
  if (flow_st.defined()) r.visibility = visibility(g, flow_st);
  return r;
}

}  // namespace epc::hmp
