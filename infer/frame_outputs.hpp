#pragma once
// Everything written for one frame (docs/infer.md): the network-size maps of the graphs,
// resampled to the original image size, encoded into OUT/<kind>/<key>.png (and .ply).
#include <filesystem>
#include <string>
#include <vector>

#include "data/kitti_io.hpp"
#include "infer/graphs.hpp"
#include "infer/inputs.hpp"
#include "data/maps.hpp"

namespace epc::infer {

struct OutputOptions {
  bool ply = false;           // cloud/<key>.ply
  float motion_range = 1.0f;  // |M_d| component (metres) drawn at full colour in motion3d/
};

struct FrameData {
  const data::ImageRGB* original = nullptr;  // the input frame at its own size
  Camera camera;                             // in the original image's pixels
  const data::Map* depth = nullptr;                // network-size depth [1,h,w]
  const PairResult* pair = nullptr;          // null for a frame without a successor
};

// Writes the frame's files under out and returns their paths relative to out, in the order
// depth, depth_color, disp, [cloud], then with a pair flow, flow_color, disp_next, mask,
// motion3d, residual, rigid_error.
std::vector<std::string> write_frame_outputs(const std::filesystem::path& out, const std::string& key,
                                             const FrameData& frame, const OutputOptions& options);

}  // namespace epc::infer
