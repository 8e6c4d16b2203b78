#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Gradient of correlation with respect to a, shared-memory tiles (common/correlation_tiled_bwd.glsl).
const bool WRT_B = false;
#include "correlation_tiled_bwd.glsl"
