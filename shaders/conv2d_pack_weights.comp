#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// variant: texel
// The weights of conv2d_column_quads(_bwd_data) in their layout: w [OC,C,KK] -> packed
// [G][inner][row] with G groups of OCN channels of one side (forward: output channels, inner =
// C; input gradient: input channels, inner = OC); element k < OCN * KK of (g, i) is the weight of
// grouped channel g * OCN + k / KK, inner channel i and tap k % KK, the rest (and channels past
// the end) zero. Four consecutive values per invocation (row is a multiple of 4), stored as one
// vec4: the stores are per-lane loops on lavapipe, one per vec4 instead of per float.
#include "epc.glsl"
#include "tensor_io.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(push_constant) uniform PackPush {
  uint grouped, inner, KK, OCN;  // channels of the grouped side, of the other side; taps; group size
  uint row;                      // floats per (group, inner channel): OCN * KK rounded up to 4
  uint total;
  uint outer_stride, inner_stride;  // w's strides of a grouped and of an inner channel
} pc;
EPC_INPUT(0, w)
layout(std430, binding = 1) writeonly buffer Packed { vec4 packed[]; };
void main() {
  const uint q = flat_invocation(EPC_LOCAL);
  if (q * 4u >= pc.total) return;
  vec4 v;
  [[unroll]] for (uint e = 0u; e < 4u; ++e) {
    const uint i = q * 4u + e;
    const uint k = i % pc.row, inner = (i / pc.row) % pc.inner, g = i / (pc.row * pc.inner);
    const uint ch = g * pc.OCN + k / pc.KK;
    const bool live = k < pc.OCN * pc.KK && ch < pc.grouped;
    const float x = READ(w, live ? ch * pc.outer_stride + inner * pc.inner_stride + k % pc.KK : 0u);
    v[e] = live ? x : 0.0;
  }
  packed[q] = v;
}
