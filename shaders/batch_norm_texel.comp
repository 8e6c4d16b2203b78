#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// batch_norm.comp with x read through R32F and RGBA32F texel buffers (bindings 0 and 5, the
// same tensor): a texel fetch is one gather on lavapipe, a storage-buffer load a per-lane loop.
// The same arithmetic: the same bits.
layout(binding = 0) uniform samplerBuffer x1;
layout(binding = 5) uniform samplerBuffer x4;
#define LOAD1(i) texelFetch(x1, int(i)).x
#define LOAD4(i) texelFetch(x4, int(i))
#include "batch_norm_apply.glsl"
