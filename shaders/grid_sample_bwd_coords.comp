#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Gradient of grid_sample / flow_warp with respect to the coordinates, storage-buffer loads
// (common/grid_sample_bwd_coords.glsl).
#include "grid_sample_bwd_coords.glsl"
