#pragma once
// Error images in the KITTI devkit's log colour code (devkit io_disp.h / io_flow.h,
// errorImage with log_colors = true): each pixel with valid ground truth gets the colour of
// the bin its normalised error n falls in, n = min(err / 3 px, 20 * err / |gt|), so n = 1 is
// the outlier boundary (3 px or 5 %). Bins, upper-exclusive, from dark blue to dark red:
// 0, 1/16, 1/8, 1/4, 1/2, 1, 2, 4, 8, 16, inf. Pixels valid only in the occluded ("occ")
// ground truth, not in the "noc" one, are drawn at half brightness, as the devkit does;
// pixels without ground truth are black. Unlike the devkit, which paints a 3x3 block per
// pixel to make sparse LiDAR points visible, each pixel is painted alone (the image stays
// exact; the devkit's blocks let later pixels overwrite earlier ones).
#include <array>
#include <cstdint>

#include "data/kitti_io.hpp"

namespace epc::eval {

// RGB of the log-colour bin of normalised error n (n >= 0).
std::array<uint8_t, 3> log_error_colour(double normalised_error);

// gt_noc optional: without it every valid pixel is drawn at full brightness.
data::ImageRGB disparity_error_image(const data::ScalarMap& pred, const data::ScalarMap& gt_occ,
                                     const data::ScalarMap* gt_noc = nullptr);
data::ImageRGB flow_error_image(const data::FlowMap& pred, const data::FlowMap& gt_occ,
                                const data::FlowMap* gt_noc = nullptr);
// Depth in metres: n = 20 * |pred - gt| / gt (the devkit's relative term, so n = 1 is 5 %
// relative error); valid where min_depth < gt < max_depth. pred as scored (scaled, clamped).
data::ImageRGB depth_error_image(const float* pred, const float* gt, int width, int height, float min_depth,
                                 float max_depth);

}  // namespace epc::eval
