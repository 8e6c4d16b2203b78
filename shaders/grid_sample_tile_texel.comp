#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// grid_sample / flow_warp tiled path with the image and coordinate loads through RGBA32F uniform
// texel buffers (bindings 0, 1): on lavapipe a vec4 texel fetch costs about a quarter of a vec4
// storage-buffer load (docs/kernels.md). Same math as grid_sample_tile.comp.
#define TILE_TEXEL 1
#include "grid_sample_tile.glsl"
