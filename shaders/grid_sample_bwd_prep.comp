#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_arithmetic : require
// Image gradient of grid_sample / flow_warp, pass 1 of 3: M = max |dy| into the accumulator
// header (acc[hdr], zeroed before), as the bits of |dy| (non-negative floats order like their
// bits, so an integer atomicMax gives the exact maximum in any order; any non-finite dy
// gives bits >= 0x7f800000). Each invocation scans 64 floats.
#include "epc.glsl"
#include "sample.glsl"
layout(local_size_x = 64) in;
// COALESCED (tiled and generic variants, GPUs): a workgroup scans 4096 floats, invocation l
// the vec4s l, l + 64, ... of them (consecutive invocations, consecutive vec4s); else
// (lanes8) every invocation its own 64 consecutive floats (lavapipe: a contiguous chunk per
// lane). The maximum does not depend on the layout.
layout(constant_id = 0) const bool COALESCED = false;
layout(std430, binding = 0) readonly buffer DY { float dy[]; };
layout(std430, binding = 0) readonly buffer DY4 { vec4 dy4[]; };
layout(std430, binding = 1) buffer Acc { uint acc[]; };

void main() {
  uint m = 0u;
  if (COALESCED) {
    const uint l = gl_LocalInvocationID.x, b = (flat_invocation(64u) - l) * 64u;  // the workgroup's 4096 floats
    if (b + 4096u <= pc.count) {
      [[unroll]] for (uint k = 0u; k < 16u; ++k) {
        const uvec4 u = floatBitsToUint(abs(dy4[b / 4u + k * 64u + l]));
        m = max(m, max(max(u.x, u.y), max(u.z, u.w)));
      }
    } else {
      for (uint i = b + l; i < min(b + 4096u, pc.count); i += 64u) m = max(m, floatBitsToUint(abs(dy[i])));
    }
  } else {
    const uint b = flat_invocation(64u) * 64u;
    if (b + 64u <= pc.count) {
      [[unroll]] for (uint k = 0u; k < 16u; ++k) {
        const uvec4 u = floatBitsToUint(abs(dy4[b / 4u + k]));
        m = max(m, max(max(u.x, u.y), max(u.z, u.w)));
      }
    } else {
      for (uint i = b; i < pc.count; ++i) m = max(m, floatBitsToUint(abs(dy[i])));
    }
  }
  m = subgroupMax(m);  // any subgroup size: one atomicMax per subgroup
  if (subgroupElect() && m != 0u) atomicMax(acc[pc.hdr], m);
}
