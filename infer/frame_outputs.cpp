#include "infer/frame_outputs.hpp"

#include "engine/error.hpp"
#include "data/colormaps.hpp"
#include "infer/writers.hpp"

namespace fs = std::filesystem;

namespace epc::infer {

std::vector<std::string> write_frame_outputs(const fs::path& out, const std::string& key, const FrameData& frame,
                                             const OutputOptions& options) {
  if (!frame.original || !frame.depth) throw Error("write_frame_outputs: frame " + key + " lacks its image or depth");
  const int W = frame.original->width, H = frame.original->height;
  const data::Intrinsics& k = frame.camera.k;
  const double baseline = frame.camera.baseline;
  std::vector<std::string> written;
  auto path = [&](const char* kind, const char* ext = ".png") {
    const std::string rel = std::string(kind) + "/" + key + ext;
    written.push_back(rel);
    return out / rel;
  };

  const data::Map depth = resize_bilinear(*frame.depth, W, H);
  write_kitti_scalar(path("depth"), depth);
  write_rgb(path("depth_color"), data::colorize_depth(depth));
  write_kitti_scalar(path("disp"), disparity_from_depth(depth, k.fx, baseline));
  if (options.ply) write_ply(path("cloud", ".ply"), depth, *frame.original, k);
  if (!frame.pair) return written;

  const PairResult& p = *frame.pair;
  const data::Map flow = data::resize_flow(p.flow, W, H);
  write_kitti_flow(path("flow"), flow);
  write_rgb(path("flow_color"), data::colorize_flow(flow));
  // Disparity of t+1 at p + F: the warped depth is 0 where p + F left frame t+1, so the
  // resampling keeps those pixels invalid instead of blending them into small depths.
  write_kitti_scalar(path("disp_next"), disparity_from_depth(data::resize_valid(p.depth_next_warped, W, H), k.fx, baseline));
  if (!p.mask.data.empty()) write_grey8(path("mask"), resize_bilinear(p.mask, W, H));
  const data::Map motion = resize_bilinear(p.object_motion, W, H);
  write_rgb(path("motion3d"), data::colorize_motion(motion, options.motion_range));
  write_kitti_scalar(path("residual"), channel_norm(motion));
  write_grey16_unit(path("rigid_error"), resize_bilinear(p.rigid_error, W, H));
  write_kitti_scalar(path("residual_flow"), residual_flow(depth, flow, p.transform, k));
  return written;
}

}  // namespace epc::infer
