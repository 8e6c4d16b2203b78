#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#extension GL_KHR_shader_subgroup_arithmetic : require
// Winograd weight gradient's product: P[s][xi][o][in] = the sum over the tile quads q of split s
// of dot(D[xi][o][q], U[xi][in][q]) (4 tiles per vec4). A workgroup of LOCAL lanes owns OB output
// and IB input channels of one xi and split; its lanes take every LOCAL-th quad (neighbouring
// quads, so one fetch of the subgroup reads neighbouring vec4s) and subgroupAdd sums the lanes:
// the host takes this kernel only where one subgroup holds the workgroup. Per quad a lane makes
// OB + IB texel fetches for 4 OB IB multiply-adds.
#include "epc.glsl"
#include "winograd.glsl"
const uint LOCAL = 8u;
layout(local_size_x = LOCAL) in;
layout(constant_id = 2) const uint OB = 8u;
layout(constant_id = 3) const uint IB = 8u;
layout(push_constant) uniform WgradPush { uint OUT, IN, TQ, QS; } pc;  // QS: quads per split
layout(binding = 0) uniform samplerBuffer d_t;  // [AA, OUT, TQ] vec4
layout(binding = 1) uniform samplerBuffer u_t;  // [AA, IN, TQ] vec4
layout(std430, binding = 2) writeonly buffer P { float p[]; };  // [S, AA, OUT, IN]
void main() {
  const uint i0 = gl_WorkGroupID.x * IB, o0 = gl_WorkGroupID.y * OB;
  const uint xi = gl_WorkGroupID.z % AA, s = gl_WorkGroupID.z / AA;
  const uint q0 = s * pc.QS, q1 = min(pc.TQ, q0 + pc.QS);
  uint db[OB], ub[IB];
  [[unroll]] for (uint o = 0u; o < OB; ++o) db[o] = (xi * pc.OUT + min(o0 + o, pc.OUT - 1u)) * pc.TQ;
  [[unroll]] for (uint i = 0u; i < IB; ++i) ub[i] = (xi * pc.IN + min(i0 + i, pc.IN - 1u)) * pc.TQ;
  float acc[OB * IB];
  [[unroll]] for (uint k = 0u; k < OB * IB; ++k) acc[k] = 0.0;
  for (uint q = q0 + gl_LocalInvocationID.x; q < q1; q += LOCAL) {
    vec4 dv[OB];
    [[unroll]] for (uint o = 0u; o < OB; ++o) dv[o] = texelFetch(d_t, int(db[o] + q));
    [[unroll]] for (uint i = 0u; i < IB; ++i) {
      const vec4 uv = texelFetch(u_t, int(ub[i] + q));
      [[unroll]] for (uint o = 0u; o < OB; ++o) acc[o * IB + i] += dot(dv[o], uv);
    }
  }
  [[unroll]] for (uint k = 0u; k < OB * IB; ++k) acc[k] = subgroupAdd(acc[k]);
  if (gl_LocalInvocationID.x != 0u) return;
  const uint plane = (s * AA + xi) * pc.OUT;
  [[unroll]] for (uint o = 0u; o < OB; ++o)
    [[unroll]] for (uint i = 0u; i < IB; ++i)
      if (o0 + o < pc.OUT && i0 + i < pc.IN) p[(plane + o0 + o) * pc.IN + i0 + i] = acc[o * IB + i];
}
