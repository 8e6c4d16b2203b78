#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// hmp::neg_log_one_minus (L_vis of EPC eq. 3): y = -log(1 - clamp(s, 0, hi)), hi = 1 - 1e-6
// (push constant), so that s = 1 gives a large finite loss (-log(1e-6) = 13.8) instead of inf.
#include "epc.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 0) readonly buffer X4 { vec4 x4[]; };
layout(std430, binding = 1) writeonly buffer Y { float y[]; };
layout(std430, binding = 1) writeonly buffer Y4 { vec4 y4[]; };
layout(push_constant) uniform P { uint n; float hi; } p;
void main() {
  uint b = ew_begin();
  if (b + EW_CHUNK <= p.n) {
    [[unroll]] for (uint k = 0u; k < EW_CHUNK / 4u; ++k)
      y4[b / 4u + k] = -log(vec4(1.0) - clamp(x4[b / 4u + k], vec4(0.0), vec4(p.hi)));
  } else {
    for (uint i = b; i < p.n; ++i) y[i] = -log(1.0 - clamp(x[i], 0.0, p.hi));
  }
}
