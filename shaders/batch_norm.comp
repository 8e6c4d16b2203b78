#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// y = (x - mean[c]) * invstd[c] * gamma[c] + beta[c]. Grid (chunks of the plane, C, N): each
// invocation owns 16 consecutive values of one (n, c) plane, so no index division. x through
// storage buffers: the fallback of batch_norm_texel.comp for tensors past the texel limits.
layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 0) readonly buffer X4 { vec4 x4[]; };
#define LOAD1(i) x[i]
#define LOAD4(i) x4[i]
#include "batch_norm_apply.glsl"
