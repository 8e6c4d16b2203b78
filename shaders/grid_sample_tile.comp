#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// grid_sample / flow_warp tiled path, storage-buffer loads (see common/grid_sample_tile.glsl).
#include "grid_sample_tile.glsl"
