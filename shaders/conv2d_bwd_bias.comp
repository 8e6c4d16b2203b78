#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
// Gradient of conv2d for its bias, first pass: partial[s][oc] = the sum of dy[n, oc, oy, :]
// over the output rows (n, oy) of split s, in order. conv2d_bwd_weight_reduce then sums the
// splits in order (and adds to db when accumulating): no atomics, no barriers, no subgroup
// operations, the same bits on every run. Invocation i takes channel i % OC of split i / OC.
#include "epc.glsl"
#include "tensor_io.glsl"
#include "conv2d_push.glsl"
layout(local_size_x = EPC_LOCAL) in;
EPC_INPUT(0, dy)
layout(std430, binding = 1) writeonly buffer Part { float part[]; };  // [splits][OC]
void main() {
  const uint total = pc.OC * pc.splits;
  for (uint i = gl_GlobalInvocationID.x; i < total; i += gl_NumWorkGroups.x * EPC_LOCAL) {
    const uint oc = i % pc.OC, split = i / pc.OC;
    const uint row0 = split * pc.split_rows, row1 = min(row0 + pc.split_rows, pc.N * pc.OH);
    float s = 0.0;
    for (uint row = row0; row < row1; ++row) {
      const uint n = row / pc.OH, oy = row % pc.OH;
      const uint base = ((n * pc.OC + oc) * pc.OH + oy) * pc.OW;
      for (uint ox = 0u; ox < pc.OW; ++ox) s += READ(dy, base + ox);
    }
    part[i] = s;
  }
}
