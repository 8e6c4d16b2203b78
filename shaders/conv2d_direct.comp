#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
// Register-blocked direct convolution for devices with 8-lane subgroups (lavapipe), used for
// the forward pass (MODE 0) and for the gradient with respect to the input (MODE 1, the
// "transposed" convolution of dy with the same OIHW weights).
//
// The 8 lanes of a subgroup take 8 consecutive output channels; each invocation computes
// Q such channel groups x R output rows x P output pixels (Q*R*P accumulators, all in
// registers after unrolling: every loop bound is a specialization constant). All lanes of a
// subgroup share the same pixel tile, so a row segment of the input tile is loaded once, lane
// l holding pixel l of each 8-pixel segment, and handed to every lane with subgroupShuffle
// (constant index after unrolling: one vector permute). Each lane loads its own channel's
// weights. On lavapipe a buffer load costs a per-lane loop while a shuffle or an FMA is one
// vector instruction, so the tile maximises FMAs per loaded float.
//
// Tile geometry (computed by the host, see conv2d.cpp):
//   MODE 0: output pixel (r, p) with tap (ky, kx) reads input tile row r*SH + ky*DH and
//           column p*SW + kx*DW; the tile starts at (oy0*SH - PH, ox0*SW - PW).
//   MODE 1: dx pixel (r, p) with tap (ky, kx) reads dy tile row (r + E0H - ky*DH) / SH when
//           that divides exactly (else the tap does not reach it); likewise for columns. The
//           tile origin is aligned to the stride (R % SH == 0, P % SW == 0) so that which taps
//           reach which pixel is known at compile time.
// Out-of-range input taps read 0 (the loads are clamped to a valid address and selected).
layout(std430, binding = 0) readonly buffer In { float src[]; };  // x (MODE 0) or dy (MODE 1)
layout(std430, binding = 1) readonly buffer Wt { float w[]; };
#define LOAD_SRC(i) src[i]
#define LOAD_W(i) w[i]
#include "conv2d_direct.glsl"
