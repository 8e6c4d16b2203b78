#version 450
#extension GL_GOOGLE_include_directive : require
// dx[n, c, i] (=, +=) dy[n, c] / (H*W).
#include "epc.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(std430, binding = 0) readonly buffer DY { float dy[]; };
layout(std430, binding = 1) buffer DX { float dx[]; };
layout(push_constant) uniform P { uint n; uint hw; uint accumulate; } p;
void main() {
  uint i = flat_invocation(EPC_LOCAL);
  if (i >= p.n) return;
  float g = dy[i / p.hw] / float(p.hw);
  dx[i] = p.accumulate != 0u ? dx[i] + g : g;
}
