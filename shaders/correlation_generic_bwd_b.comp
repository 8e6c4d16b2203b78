#version 450
#extension GL_GOOGLE_include_directive : require
// Gradient of correlation with respect to b, one element per invocation (common/correlation_generic_bwd.glsl).
const bool WRT_B = true;
#include "correlation_generic_bwd.glsl"
