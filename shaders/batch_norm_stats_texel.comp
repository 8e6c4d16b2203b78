#version 450
#extension GL_GOOGLE_include_directive : require
// batch_norm_stats.comp with x read through R32F and RGBA32F texel buffers (bindings 0 and 2,
// the same tensor): on lavapipe a storage-buffer load is a per-lane loop, a texel fetch one
// gather. The same loads in the same order: the same bits.
layout(binding = 0) uniform samplerBuffer x1;
layout(binding = 2) uniform samplerBuffer x4;
#define LOAD1(i) texelFetch(x1, int(i)).x
#define LOAD4(i) texelFetch(x4, int(i))
#include "batch_norm_stats.glsl"
