#version 450
#extension GL_GOOGLE_include_directive : require
// Correlation forward, kernel variant generic: one output element per invocation, plain
// global loads, no shared memory, no barrier, no subgroup operation. The correctness
// fallback, and an implementation independent of the tiled one that the tests compare bit
// for bit (same order: channels in order, then one multiply by inv_c).
#include "epc.glsl"
#include "correlation_gpu.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(std430, binding = 0) readonly buffer A { float a[]; };
layout(std430, binding = 1) readonly buffer B { float b[]; };
layout(std430, binding = 2) writeonly buffer Out { float o[]; };

void main() {
  const uint i = flat_invocation(EPC_LOCAL);
  if (i >= pc.groups) return;
  const uint hw = pc.H * pc.W, q = i % hw, k = (i / hw) % pc.K, n = i / (hw * pc.K);
  const int y = int(q / pc.W), x = int(q % pc.W);
  const int sy = y + int(k / DD) - DMAX, sx = x + int(k % DD) - DMAX;
  float acc = 0.0;
  if (sy >= 0 && sy < int(pc.H) && sx >= 0 && sx < int(pc.W)) {  // else b reads 0 for every channel
    const uint s = uint(sy) * pc.W + uint(sx);
    for (uint c = 0u; c < pc.C; ++c) acc = fma(a[(n * pc.C + c) * hw + q], b[(n * pc.C + c) * hw + s], acc);
  }
  o[i] = acc * pc.inv_c;
}
