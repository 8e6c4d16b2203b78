#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
// Correlation (cost volume) forward, storage-buffer loads (the fallback of
// correlation_texel.comp); tile and lane layout in common/correlation.glsl.
#include "correlation.glsl"
layout(std430, binding = 0) readonly buffer A { float a[]; };
layout(std430, binding = 1) readonly buffer B { float b[]; };
layout(std430, binding = 1) readonly buffer B4 { vec4 b4[]; };
layout(std430, binding = 2) writeonly buffer Out { float o[]; };
#define CORR_A(i) a[i]
#define B_F b
#define B_F4 b4
#include "correlation_fwd.glsl"
