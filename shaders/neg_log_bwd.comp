#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Gradient of y = -log(1 - clamp(s, 0, hi)): ds = dy / (1 - s) on the closed interval
// [0, hi] (as torch.clamp passes it), 0 outside, where the clamp is active.
#include "epc.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 0) readonly buffer X4 { vec4 x4[]; };
layout(std430, binding = 1) readonly buffer DY { float dy[]; };
layout(std430, binding = 1) readonly buffer DY4 { vec4 dy4[]; };
layout(std430, binding = 2) buffer DX { float dx[]; };
layout(std430, binding = 2) buffer DX4 { vec4 dx4[]; };
layout(push_constant) uniform P { uint n; float hi; uint accumulate; } p;
float d(float s) { return (s >= 0.0 && s <= p.hi) ? 1.0 / (1.0 - s) : 0.0; }
void main() {
  uint b = ew_begin();
  if (b + EW_CHUNK <= p.n) {
    [[unroll]] for (uint k = 0u; k < EW_CHUNK / 4u; ++k) {
      uint q = b / 4u + k;
      vec4 s = x4[q];
      vec4 g = dy4[q] * vec4(d(s.x), d(s.y), d(s.z), d(s.w));
      dx4[q] = p.accumulate != 0u ? dx4[q] + g : g;
    }
  } else {
    for (uint i = b; i < p.n; ++i) {
      float g = dy[i] * d(x[i]);
      dx[i] = p.accumulate != 0u ? dx[i] + g : g;
    }
  }
}
