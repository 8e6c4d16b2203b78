#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// batch_norm_bwd_data.comp with x, dy and y read through R32F texel buffers (bindings 0, 1, 6)
// and RGBA32F ones (7, 8, 9): the same arithmetic, the same bits.
layout(binding = 0) uniform samplerBuffer x1;
layout(binding = 1) uniform samplerBuffer dy1;
layout(binding = 6) uniform samplerBuffer y1;
layout(binding = 7) uniform samplerBuffer x4;
layout(binding = 8) uniform samplerBuffer dy4;
layout(binding = 9) uniform samplerBuffer y4;
#define LX1(i) texelFetch(x1, int(i)).x
#define LX4(i) texelFetch(x4, int(i))
#define LDY1(i) texelFetch(dy1, int(i)).x
#define LDY4(i) texelFetch(dy4, int(i))
#define LY1(i) texelFetch(y1, int(i)).x
#define LY4(i) texelFetch(y4, int(i))
#include "batch_norm_bwd_data.glsl"
