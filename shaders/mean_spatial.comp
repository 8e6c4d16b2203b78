#version 450
#extension GL_GOOGLE_include_directive : require
// y[n, c] = mean over the H*W values of plane (n, c), summed in order (pose heads reduce a
// few dozen values per plane). Planes longer than one invocation may loop (lavapipe's loop
// limit, docs/kernels.md) go in chunks: invocation f = k * planes + j writes chunk k's sum of
// plane j over H*W, which sum_splits adds in order.
#include "epc.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 1) writeonly buffer Y { float y[]; };
layout(push_constant) uniform P { uint planes; uint hw; uint chunk; } p;
void main() {
  const uint f = flat_invocation(EPC_LOCAL);
  if (f >= p.planes * ((p.hw + p.chunk - 1u) / p.chunk)) return;
  const uint j = f % p.planes, i0 = (f / p.planes) * p.chunk, i1 = min(i0 + p.chunk, p.hw);
  float s = 0.0;
  for (uint i = i0; i < i1; ++i) s += x[j * p.hw + i];
  y[f] = s / float(p.hw);
}
