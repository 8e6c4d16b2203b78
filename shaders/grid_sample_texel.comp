#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// grid_sample / flow_warp forward, general path, image taps and coordinates through uniform
// texel buffers (R32F image; coordinates RGBA32F when VEC4, else R32F): a texel fetch is a
// SIMD gather on lavapipe, a storage-buffer load a per-lane loop. Same math as grid_sample.comp.
#define SAMPLE_TEXEL 1
#include "grid_sample.glsl"
