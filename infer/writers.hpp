#pragma once
// The files epc-infer writes (contract in docs/infer.md): KITTI depth / disparity / flow PNGs
// through data/kitti_io, 8- and 16-bit grey PNGs, colour PNGs and binary PLY point clouds.
// Every writer creates missing parent folders and throws an Error naming the file.
#include <cstddef>
#include <filesystem>

#include <Eigen/Geometry>

#include "data/calibration.hpp"
#include "data/kitti_io.hpp"
#include "data/maps.hpp"

namespace epc::infer {

// The largest value a KITTI uint16 / 256 PNG holds.
constexpr float kMaxKittiValue = 65535.0f / 256.0f;

// uint16 value * 256 (KITTI depth, disparity and |M_d|): values clamped to kMaxKittiValue,
// non-positive and non-finite values written as 0 (invalid).
void write_kitti_scalar(const std::filesystem::path& file, const data::Map& map);
// KITTI flow PNG of a [2,H,W] flow, every pixel valid.
void write_kitti_flow(const std::filesystem::path& file, const data::Map& flow);
// 8-bit grey round(255 * v), v clamped to [0, 1] (the moving-object mask).
void write_grey8(const std::filesystem::path& file, const data::Map& map);
// 16-bit grey round(65535 * v), v clamped to [0, 1] (the rigid photometric error).
void write_grey16_unit(const std::filesystem::path& file, const data::Map& map);
void write_rgb(const std::filesystem::path& file, const data::ImageRGB& image);

// disparity = fx * baseline / depth (0 where depth <= 0).
data::Map disparity_from_depth(const data::Map& depth, double fx, double baseline);
// Per-pixel Euclidean length over the channels: [C,H,W] -> [1,H,W].
data::Map channel_norm(const data::Map& map);
// |F(p) - F_rigid(p)| [1,H,W] in pixels, F_rigid(p) = pi(K T phi(p | D)) - p: the part of the
// flow F [2,H,W] that the camera motion T_t->t+1 with depth D [1,H,W] does not explain (the
// residual flow of the paper's graph-cut baseline). 0 where D is not positive and finite or the
// moved point is not in front of the camera.
data::Map residual_flow(const data::Map& depth, const data::Map& flow, const Eigen::Isometry3d& T,
                        const data::Intrinsics& k);

// Binary little-endian PLY: one vertex (x, y, z float32 in the camera frame, metres; red,
// green, blue uint8) per pixel with a positive finite depth, X = (x - cx) / fx * d,
// Y = (y - cy) / fy * d, Z = d. depth and colour have the same size. Returns the vertex count.
size_t write_ply(const std::filesystem::path& file, const data::Map& depth, const data::ImageRGB& colour,
                 const data::Intrinsics& k);

}  // namespace epc::infer
