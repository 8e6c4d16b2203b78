#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_arithmetic : require
// Image gradient of grid_sample / flow_warp as a gather, pass 0: dy [N,C,P] to pixel-major
// dyt [N,P,CP] (CP = C rounded up to 4, channels past C zero), so that the gather loads the
// channels of one output pixel as vec4s instead of one scalar gather per channel; and, as
// grid_sample_bwd_prep.comp, M = max |dy| into hdr[pc.hdr] as float bits (atomicMax).
// Invocation: 4 pixels x 4 channels (4 loads, a register transpose, 4 vec4 stores).
#include "epc.glsl"
#include "sample.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const bool VEC4 = false;  // P % 4 == 0
layout(std430, binding = 0) readonly buffer DY { float dy[]; };
layout(std430, binding = 0) readonly buffer DY4 { vec4 dy4[]; };
layout(std430, binding = 1) writeonly buffer DT4 { vec4 dyt4[]; };
layout(std430, binding = 2) buffer Hdr { uint hdr[]; };

void main() {
  const uint t = flat_invocation(EPC_LOCAL);
  const uint P = pc.Ho * pc.Wo, CQ = (pc.C + 3u) / 4u;
  uint m = 0u;
  if (t < pc.N * pc.runs * CQ) {
    const uint q = t % CQ, run = (t / CQ) % pc.runs, n = t / (CQ * pc.runs);
    const uint p0 = run * 4u;
    vec4 rows[4];  // rows[j]: channel 4q + j, pixels p0 .. p0 + 3
    [[unroll]] for (uint j = 0u; j < 4u; ++j) {
      const uint c = 4u * q + j;
      const uint cc = min(c, pc.C - 1u);
      vec4 v;
      if (VEC4) {
        v = dy4[((n * pc.C + cc) * P + p0) / 4u];
      } else {
        [[unroll]] for (uint k = 0u; k < 4u; ++k) {
          const float s = dy[(n * pc.C + cc) * P + min(p0 + k, P - 1u)];
          v[k] = p0 + k < P ? s : 0.0;
        }
      }
      rows[j] = c < pc.C ? v : vec4(0.0);
      const uvec4 u = floatBitsToUint(abs(rows[j]));
      m = max(m, max(max(u.x, u.y), max(u.z, u.w)));
    }
    [[unroll]] for (uint k = 0u; k < 4u; ++k) {
      if (p0 + k >= P) break;
      dyt4[(n * P + p0 + k) * CQ + q] = vec4(rows[0][k], rows[1][k], rows[2][k], rows[3][k]);
    }
  }
  m = subgroupMax(m);
  if (subgroupElect() && m != 0u) atomicMax(hdr[pc.hdr], m);
}
