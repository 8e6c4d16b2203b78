#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Gradient of grid_sample / flow_warp with respect to the coordinates, image taps and
// coordinates through R32F uniform texel buffers (common/grid_sample_bwd_coords.glsl).
#define SAMPLE_TEXEL 1
#include "grid_sample_bwd_coords.glsl"
