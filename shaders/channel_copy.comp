#version 450
#extension GL_GOOGLE_include_directive : require
// dst[n, dst_c0 + c] (=, +=) src[n, src_c0 + c] for c < count, per (n, c) plane of HW floats.
// Serves concat and slice along channels, forward and backward.
#include "epc.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(std430, binding = 0) readonly buffer Src { float src[]; };
layout(std430, binding = 1) buffer Dst { float dst[]; };
layout(push_constant) uniform P { uint HW, src_C, src_c0, dst_C, dst_c0, accumulate; } p;
void main() {
  uint c = gl_WorkGroupID.y, n = gl_WorkGroupID.z;
  uint begin = (gl_WorkGroupID.x * EPC_LOCAL + gl_LocalInvocationID.x) * EW_CHUNK;
  if (begin >= p.HW) return;
  uint s = (n * p.src_C + p.src_c0 + c) * p.HW, d = (n * p.dst_C + p.dst_c0 + c) * p.HW;
  for (uint i = begin; i < min(begin + EW_CHUNK, p.HW); ++i)
    dst[d + i] = p.accumulate != 0u ? dst[d + i] + src[s + i] : src[s + i];
}
