#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Gradient of y = scale * sum(x): dx (=, +=) scale * dy[0].
#include "epc.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(std430, binding = 0) readonly buffer DY { float dy[]; };
layout(std430, binding = 1) buffer DX { float dx[]; };
layout(std430, binding = 1) buffer DX4 { vec4 dx4[]; };
layout(push_constant) uniform P { uint n; float scale; uint accumulate; } p;
void main() {
  float g = dy[0] * p.scale;
  uint b = ew_begin();
  if (b + EW_CHUNK <= p.n) {
    [[unroll]] for (uint k = 0u; k < EW_CHUNK / 4u; ++k) {
      uint q = b / 4u + k;
      dx4[q] = p.accumulate != 0u ? dx4[q] + g : vec4(g);
    }
  } else {
    for (uint i = b; i < p.n; ++i) dx[i] = p.accumulate != 0u ? dx[i] + g : g;
  }
}
