#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Backward pass 3: dx = gamma * invstd * (dy - mean(dy) - xhat * mean(dy * xhat)) with batch
// statistics (TRAINING), or gamma * invstd * dy with running statistics (constants).
// Storage-buffer loads: the fallback of batch_norm_bwd_data_texel.comp past the texel limits.
layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 0) readonly buffer X4 { vec4 x4[]; };
layout(std430, binding = 1) readonly buffer DY { float dy[]; };
layout(std430, binding = 1) readonly buffer DY4 { vec4 dy4[]; };
layout(std430, binding = 6) readonly buffer Y { float y[]; };  // the fused relu's output (RELU)
layout(std430, binding = 6) readonly buffer Y4 { vec4 y4[]; };
#define LX1(i) x[i]
#define LX4(i) x4[i]
#define LDY1(i) dy[i]
#define LDY4(i) dy4[i]
#define LY1(i) y[i]
#define LY4(i) y4[i]
#include "batch_norm_bwd_data.glsl"
