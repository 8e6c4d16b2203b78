#version 450
#extension GL_GOOGLE_include_directive : require
// The weights of conv2d_column_quads(_bwd_data) in their layout: w [OC,C,KK] -> packed
// [G][inner][row] with G groups of OCN channels of one side (forward: output channels, inner =
// C; input gradient: input channels, inner = OC); element k < OCN * KK of (g, i) is the weight of
// grouped channel g * OCN + k / KK, inner channel i and tap k % KK, the rest (and channels past
// the end) zero. One value per invocation.
#include "epc.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(push_constant) uniform PackPush {
  uint grouped, inner, KK, OCN;  // channels of the grouped side, of the other side; taps; group size
  uint row;                      // floats per (group, inner channel): OCN * KK rounded up to 4
  uint total;
  uint outer_stride, inner_stride;  // w's strides of a grouped and of an inner channel
} pc;
layout(std430, binding = 0) readonly buffer W { float w[]; };
layout(std430, binding = 1) writeonly buffer Packed { float packed[]; };
void main() {
  const uint i = flat_invocation(EPC_LOCAL);
  if (i >= pc.total) return;
  const uint k = i % pc.row, inner = (i / pc.row) % pc.inner, g = i / (pc.row * pc.inner);
  const uint ch = g * pc.OCN + k / pc.KK;
  packed[i] = k < pc.OCN * pc.KK && ch < pc.grouped
                  ? w[ch * pc.outer_stride + inner * pc.inner_stride + k % pc.KK] : 0.0;
}
