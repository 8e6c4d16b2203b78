#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
// Second pass of the split-K reductions of the weight and bias gradients: out[i] (+)= the sum
// over splits s, in order, of partial[s][i] (pc.count elements, pc.splits splits). Fixed
// order: deterministic. A count of 4-multiples goes in vec4s (4 elements per load, the same
// adds per element: the same bits).
#include "epc.glsl"
#include "tensor_io.glsl"
#include "conv2d_push.glsl"
layout(local_size_x = EPC_LOCAL) in;
EPC_INPUT(0, part)
layout(std430, binding = 1) buffer DW { float dw[]; };
layout(std430, binding = 1) buffer DW4 { vec4 dw4[]; };
void main() {
  const uint total = pc.count, stride = gl_NumWorkGroups.x * EPC_LOCAL;
  const bool accumulate = (pc.flags & CONV_ACCUMULATE) != 0u;
  if (total % 4u == 0u) {
    const uint quads = total / 4u;
    for (uint v = gl_GlobalInvocationID.x; v < quads; v += stride) {
      vec4 s = vec4(0.0);
      for (uint k = 0u; k < pc.splits; ++k) s += READ4(part, k * quads + v);
      if (accumulate) s += dw4[v];
      dw4[v] = s;
    }
    return;
  }
  for (uint i = gl_GlobalInvocationID.x; i < total; i += stride) {
    float s = 0.0;
    for (uint k = 0u; k < pc.splits; ++k) s += READ(part, k * total + i);
    if (accumulate) s += dw[i];
    dw[i] = s;
  }
}
