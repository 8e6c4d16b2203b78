#version 450
#extension GL_GOOGLE_include_directive : require
// y[n, c] = mean over the H*W values of plane (n, c), summed in order (pose heads reduce a
// few dozen values per plane).
#include "epc.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 1) writeonly buffer Y { float y[]; };
layout(push_constant) uniform P { uint planes; uint hw; } p;
void main() {
  uint j = flat_invocation(EPC_LOCAL);
  if (j >= p.planes) return;
  float s = 0.0;
  for (uint i = 0u; i < p.hw; ++i) s += x[j * p.hw + i];
  y[j] = s / float(p.hw);
}
