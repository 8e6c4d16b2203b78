#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
// Correlation (cost volume) forward, loads through uniform texel buffers: a as R32F, b as
// RGBA32F when VEC4 (window rows as vec4s), else R32F. On lavapipe a texel fetch is a SIMD
// gather without the per-lane loop of a storage-buffer load (docs/kernels.md). Same math and
// summation order as correlation.comp; tile and lane layout in common/correlation.glsl.
#define CORR_TEXEL 1
#include "correlation.glsl"
layout(binding = 0) uniform samplerBuffer ta;
layout(binding = 1) uniform samplerBuffer tb;
layout(std430, binding = 2) writeonly buffer Out { float o[]; };
#define CORR_A(i) texelFetch(ta, int(i)).x
#define B_F tb
#define B_F4 tb
#include "correlation_fwd.glsl"
