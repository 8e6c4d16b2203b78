#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
// conv2d_bwd_weight_direct.comp with dy and x read through R32F uniform texel buffers (see
// conv2d_direct_texel.comp for why).
layout(binding = 0) uniform samplerBuffer dy_t;
layout(binding = 1) uniform samplerBuffer x_t;
#define LOAD_DY(i) texelFetch(dy_t, int(i)).x
#define LOAD_X(i) texelFetch(x_t, int(i)).x
#include "conv2d_bwd_weight_direct.glsl"
