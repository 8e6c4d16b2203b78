#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
#extension GL_EXT_control_flow_attributes : require
// First pass of a deterministic sum: partial j sums the contiguous chunk
// [j * chunk, (j + 1) * chunk) in order (chunk is a multiple of 16, so vec4 loads are aligned).
#include "epc.glsl"
#include "tensor_io.glsl"
layout(local_size_x = EPC_LOCAL) in;
EPC_INPUT(0, x)
layout(std430, binding = 1) writeonly buffer Part { float part[]; };
layout(push_constant) uniform P { uint n; uint parts; uint chunk; } p;
void main() {
  uint j = gl_GlobalInvocationID.x;
  if (j >= p.parts) return;
  uint begin = j * p.chunk, end = min(begin + p.chunk, p.n);
  vec4 s4 = vec4(0.0);
  uint i = begin;
  for (; i + 16u <= end; i += 16u) {
    uint q = i / 4u;
    s4 += (READ4(x, q) + READ4(x, q + 1u)) + (READ4(x, q + 2u) + READ4(x, q + 3u));
  }
  float s = (s4.x + s4.y) + (s4.z + s4.w);
  for (; i < end; ++i) s += READ(x, i);
  part[j] = s;
}
