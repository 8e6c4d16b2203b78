#pragma once
// Colour renderings of the outputs: depth as monodepth2 shows disparity (magma, normalised to
// the 95th percentile), optical flow on the Middlebury colour wheel (Baker et al., "A Database
// and Evaluation Methodology for Optical Flow", IJCV 2011), 3-D motion as RGB = XYZ.
#include <array>
#include <cstdint>

#include "data/kitti_io.hpp"
#include "data/maps.hpp"

namespace epc::data {

using RGB8 = std::array<uint8_t, 3>;

// Matplotlib's magma (Matt Zucker's degree-6 polynomial fit), t clamped to [0, 1].
RGB8 magma(float t);

// Depth [1,H,W] (metres, > 0) shown as its inverse on magma, from the minimum to the 95th
// percentile of the inverse depth (monodepth2's `test_simple.py` normalisation).
ImageRGB colorize_depth(const Map& depth);

// The Middlebury wheel: 55 hues (RY 15, YG 6, GC 4, CB 11, BM 13, MR 6) by the direction of
// (u, v), saturation by its length; (u, v) are normalised so that length 1 is the wheel's rim
// (full saturation); longer vectors are drawn at 75 % brightness. (0, 0) is white.
RGB8 flow_wheel_color(float u, float v);

// Flow [2,H,W] on the wheel, normalised by max_radius (pixels); 0 = the largest length in
// the map (as the Middlebury and flow_vis code do).
ImageRGB colorize_flow(const Map& flow, float max_radius = 0.0f);

// 3-D motion [3,H,W] (metres): channel c -> 128 + 127 * clamp(M_c / range, -1, 1), so no
// motion is mid grey, X (right) red, Y (down) green, Z (forward) blue.
ImageRGB colorize_motion(const Map& motion, float range);

}  // namespace epc::data
