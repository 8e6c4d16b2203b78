#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
// Second pass of the split-K reductions of the weight and bias gradients: out[i] (+)= the sum
// over splits s, in order, of partial[s][i] (pc.count elements, pc.splits splits). Fixed
// order: deterministic.
#include "epc.glsl"
#include "tensor_io.glsl"
#include "conv2d_push.glsl"
layout(local_size_x = EPC_LOCAL) in;
EPC_INPUT(0, part)
layout(std430, binding = 1) buffer DW { float dw[]; };
void main() {
  const uint total = pc.count;
  for (uint i = gl_GlobalInvocationID.x; i < total; i += gl_NumWorkGroups.x * EPC_LOCAL) {
    float s = 0.0;
    for (uint k = 0u; k < pc.splits; ++k) s += READ(part, k * total + i);
    if ((pc.flags & CONV_ACCUMULATE) != 0u) s += dw[i];
    dw[i] = s;
  }
}
