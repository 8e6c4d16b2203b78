#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// grid_sample / flow_warp forward, general path, storage-buffer loads (common/grid_sample.glsl).
#include "grid_sample.glsl"
