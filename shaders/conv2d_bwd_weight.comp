#version 450
#extension GL_GOOGLE_include_directive : require
// Generic gradient of conv2d for its weights, for any geometry and any device (the fallback
// of conv2d_bwd_weight_direct): one invocation per weight sums dy * x over the output rows
// (n, oy) of split z in a fixed order and writes split z's slice of the partial buffer that
// conv2d_bwd_weight_reduce sums (and adds to dw when accumulating).
#include "epc.glsl"
#include "conv2d_push.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(std430, binding = 0) readonly buffer DY { float dy[]; };
layout(std430, binding = 1) readonly buffer X { float x[]; };
layout(std430, binding = 2) writeonly buffer Part { float part[]; };  // [splits][OC*C*KH*KW]
void main() {
  const uint total = pc.OC * pc.C * pc.KH * pc.KW;
  const uint row0 = gl_WorkGroupID.z * pc.split_rows;
  const uint row1 = min(row0 + pc.split_rows, pc.N * pc.OH);
  for (uint i = gl_GlobalInvocationID.x; i < total; i += gl_NumWorkGroups.x * EPC_LOCAL) {
    const uint kx = i % pc.KW, ky = (i / pc.KW) % pc.KH, c = (i / (pc.KW * pc.KH)) % pc.C;
    const uint oc = i / (pc.KW * pc.KH * pc.C);
    float acc = 0.0;
    for (uint row = row0; row < row1; ++row) {
      const uint n = row / pc.OH, oy = row % pc.OH;
      const int iy = int(oy * pc.SH + ky * pc.DH) - pc.PH;
      if (iy < 0 || iy >= int(pc.H)) continue;
      for (uint ox = 0u; ox < pc.OW; ++ox) {
        const int ix = int(ox * pc.SW + kx * pc.DW) - pc.PW;
        if (ix < 0 || ix >= int(pc.W)) continue;
        acc += dy[((n * pc.OC + oc) * pc.OH + oy) * pc.OW + ox] * x[((n * pc.C + c) * pc.H + uint(iy)) * pc.W + uint(ix)];
      }
    }
    part[gl_WorkGroupID.z * total + i] = acc;
  }
}
