#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
// Register-blocked gradient of conv2d with respect to its weights, for devices with 8-lane
// subgroups (lavapipe). dw[o,c,ky,kx] = sum over (n, oy, ox) of dy[n,o,oy,ox] * x[n,c,iy,ix].
//
// Lane j of the dispatch owns input channel c = j / KHL (and, when KYL = 1, kernel row
// ky = j % KHL: for few input channels the kernel rows are spread over lanes too); each
// invocation accumulates OCB output channels x (its kernel rows) x KW taps in registers. The
// reduction runs over a fixed range of output rows (n, oy) per workgroup z (a split of K);
// each step takes P output pixels: every lane loads its own channel's x row segments, and
// the dy values, common to all lanes, are loaded once per 8 pixels (lane l holds pixel l) and
// handed round with subgroupShuffle. Each split writes its own slice of a partial buffer that
// conv2d_bwd_weight_reduce sums in split order (and adds to dw when accumulating): no atomics,
// the same bits on every run. (The epilogue only stores: a read-modify-write of every
// accumulator here would double the unrolled code and multiply the pipeline compile time.)
layout(std430, binding = 0) readonly buffer DY { float dy[]; };
layout(std430, binding = 1) readonly buffer X { float x[]; };
#define LOAD_DY(i) dy[i]
#define LOAD_X(i) x[i]
#include "conv2d_bwd_weight_direct.glsl"
