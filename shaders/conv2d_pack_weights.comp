#version 450
#extension GL_GOOGLE_include_directive : require
// The weights of conv2d_column_quads in its layout: w [OC,C,KK] -> packed [G][C][WQ * 4] with
// G = ceil(OC / OCN) groups of OCN output channels; element k < OCN * KK of (g, c) is
// w[g * OCN + k / KK][c][k % KK], the rest (and channels past OC) zero. One value per invocation.
#include "epc.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(push_constant) uniform PackPush {
  uint OC, C, KK, OCN;
  uint row;  // WQ * 4: floats per (group, input channel)
  uint total;
} pc;
layout(std430, binding = 0) readonly buffer W { float w[]; };
layout(std430, binding = 1) writeonly buffer Packed { float packed[]; };
void main() {
  const uint i = flat_invocation(EPC_LOCAL);
  if (i >= pc.total) return;
  const uint k = i % pc.row, c = (i / pc.row) % pc.C, g = i / (pc.row * pc.C);
  const uint oc = g * pc.OCN + k / pc.KK;
  packed[i] = k < pc.OCN * pc.KK && oc < pc.OC ? w[(oc * pc.C + c) * pc.KK + k % pc.KK] : 0.0;
}
