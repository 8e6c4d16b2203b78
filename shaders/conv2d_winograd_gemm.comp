#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Winograd's batched product: Mxi[o][t] = sum_in V[xi][in][o] U[xi][in][t], one xi per z group.
// Each invocation owns RQ quads of tiles (vec4s of U) and OCB output channels: per input channel
// RQ + OCB/4 texel fetches feed 4 * RQ * OCB multiply-adds.
#include "epc.glsl"
const uint LOCAL = 32u;  // 4 subgroups of 8 on lavapipe
layout(local_size_x = LOCAL) in;
layout(constant_id = 1) const uint RQ = 4u;
layout(constant_id = 2) const uint OCB = 8u;
layout(constant_id = 3) const uint CU = 4u;
layout(push_constant) uniform GemmPush { uint IN, OUTP, TQ; } pc;
layout(binding = 0) uniform samplerBuffer u_t;  // [AA, IN, TQ] vec4
layout(binding = 1) uniform samplerBuffer v_t;  // [AA, IN, OUTP / 4] vec4
layout(std430, binding = 2) writeonly buffer Mo { vec4 m[]; };  // [AA, OUTP, TQ]
void main() {
  const uint xi = gl_WorkGroupID.z, ob = gl_WorkGroupID.y * OCB;
  uint qs[RQ];
  [[unroll]] for (uint r = 0u; r < RQ; ++r) qs[r] = (gl_WorkGroupID.x * RQ + r) * LOCAL + gl_LocalInvocationID.x;
  vec4 acc[RQ * OCB];
  [[unroll]] for (uint i = 0u; i < RQ * OCB; ++i) acc[i] = vec4(0.0);
  const uint op4 = pc.OUTP / 4u;
  // CU input channels per iteration, so that each accumulator takes CU multiply-adds in a row
  // (the accumulators do not fit the registers; one add per load and store of each was
  // memory-bound); the channels past IN get zero weights.
  for (uint c0 = 0u; c0 < pc.IN; c0 += CU) {
    vec4 uv[CU * RQ];
    vec4 wv[CU * (OCB / 4u)];
    [[unroll]] for (uint cu = 0u; cu < CU; ++cu) {
      const uint c = min(c0 + cu, pc.IN - 1u);
      const uint ubase = (xi * pc.IN + c) * pc.TQ;
      [[unroll]] for (uint r = 0u; r < RQ; ++r) uv[cu * RQ + r] = texelFetch(u_t, int(ubase + min(qs[r], pc.TQ - 1u)));
      const uint vbase = (xi * pc.IN + c) * op4 + ob / 4u;
      [[unroll]] for (uint k = 0u; k < OCB / 4u; ++k)
        wv[cu * (OCB / 4u) + k] = c0 + cu < pc.IN ? texelFetch(v_t, int(vbase + k)) : vec4(0.0);
    }
    [[unroll]] for (uint o = 0u; o < OCB; ++o)
      [[unroll]] for (uint r = 0u; r < RQ; ++r)
        [[unroll]] for (uint cu = 0u; cu < CU; ++cu)
          acc[o * RQ + r] += wv[cu * (OCB / 4u) + o / 4u][o % 4u] * uv[cu * RQ + r];
  }
  [[unroll]] for (uint o = 0u; o < OCB; ++o)
    [[unroll]] for (uint r = 0u; r < RQ; ++r)
      if (qs[r] < pc.TQ) m[(xi * pc.OUTP + ob + o) * pc.TQ + qs[r]] = acc[o * RQ + r];
}
