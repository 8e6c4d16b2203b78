#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
// conv2d_direct.comp with the input, the weights and the accumulating epilogue's read of the
// output (binding 4, a view of binding 3's tensor; each element is read and then written by
// one invocation only) through R32F uniform texel buffers: on lavapipe a texel fetch of 8
// lanes is one gather, a storage-buffer load a per-lane loop.
layout(binding = 0) uniform samplerBuffer src_t;  // x (MODE 0) or dy (MODE 1)
layout(binding = 1) uniform samplerBuffer w_t;
layout(binding = 4) uniform samplerBuffer dst_t;
#define LOAD_SRC(i) texelFetch(src_t, int(i)).x
#define LOAD_W(i) texelFetch(w_t, int(i)).x
#define LOAD_DST(i) texelFetch(dst_t, int(i)).x
#include "conv2d_direct.glsl"
