// View synthesis (inverse warping), composed of reproject() and ops::grid_sample.
#include "engine/ops/op_common.hpp"
#include "engine/ops/warp.hpp"
#include "hmp/geometry.hpp"

namespace epc::hmp {

Tensor inverse_warp(Graph& g, const Tensor& image_s, const Tensor& depth_t, const Tensor& transform,
                    const Tensor& intrinsics, Tensor* valid) {
  const char* op = "inverse_warp";
  Graph::OpScope scope(g, op);
  // Every check of both parts first, so that nothing is recorded for a rejected call.
  ops::detail::require_defined(op, "image_s", image_s);
  if (image_s.shape().rank() != 4)
    throw Error(std::string(op) + ": image_s '" + image_s.name() + "' " + image_s.shape().str() +
                " must be [N, C, H, W]");
  detail::check_image(op, "depth_t", depth_t, 1);
  detail::check_same_nhw(op, "image_s", image_s, "depth_t", depth_t);
  detail::check_transform(op, transform, depth_t, "depth_t");
  detail::check_intrinsics(op, intrinsics, depth_t, "depth_t");
  const Tensor coords = reproject(g, depth_t, transform, intrinsics);
  return ops::grid_sample(g, image_s, coords, valid);
}

}  // namespace epc::hmp
