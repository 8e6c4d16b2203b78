#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
// Second pass of the split reductions (the weight and bias gradients' split-K, the broadcast
// gradients' chunks): out[i] (+)= the sum over splits s, in order, of part[s * count + i].
// Fixed order: deterministic. A count of 4-multiples goes in vec4s (4 elements per load, the
// same adds per element: the same bits).
#include "epc.glsl"
#include "tensor_io.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(push_constant) uniform P { uint count, splits, accumulate; } pc;
EPC_INPUT(0, part)
layout(std430, binding = 1) buffer Out { float dw[]; };
layout(std430, binding = 1) buffer Out4 { vec4 dw4[]; };
void main() {
  const uint total = pc.count, stride = gl_NumWorkGroups.x * EPC_LOCAL;
  if (total % 4u == 0u) {
    const uint quads = total / 4u;
    for (uint v = gl_GlobalInvocationID.x; v < quads; v += stride) {
      vec4 s = vec4(0.0);
      for (uint k = 0u; k < pc.splits; ++k) s += READ4(part, k * quads + v);
      if (pc.accumulate != 0u) s += dw4[v];
      dw4[v] = s;
    }
    return;
  }
  for (uint i = gl_GlobalInvocationID.x; i < total; i += stride) {
    float s = 0.0;
    for (uint k = 0u; k < pc.splits; ++k) s += READ(part, k * total + i);
    if (pc.accumulate != 0u) s += dw[i];
    dw[i] = s;
  }
}
