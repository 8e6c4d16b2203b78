#version 450
#extension GL_GOOGLE_include_directive : require
// Pass 1 of the batch statistics: (count, mean, M2) of each chunk, two loops over the chunk
// (mean first, then squared deviations) for accuracy. x through storage buffers: the fallback
// of batch_norm_stats_texel.comp for tensors past the texel limits.
layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 0) readonly buffer X4 { vec4 x4[]; };
#define LOAD1(i) x[i]
#define LOAD4(i) x4[i]
#include "batch_norm_stats.glsl"
