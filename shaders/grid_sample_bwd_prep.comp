#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_arithmetic : require
// Image gradient of grid_sample / flow_warp, pass 1 of 3: M = max |dy| into the accumulator
// header (acc[hdr], zeroed before), as the bits of |dy| (non-negative floats order like their
// bits, so an integer atomicMax gives the exact maximum in any order; any non-finite dy
// gives bits >= 0x7f800000). Each invocation scans PREP_FLOATS floats (the C++ side's
// kPrepFloats, engine/ops/warp.cpp).
#include "epc.glsl"
#include "sample.glsl"
layout(local_size_x = EPC_LOCAL) in;
const uint PREP_FLOATS = 64u;
const uint WG_FLOATS = EPC_LOCAL * PREP_FLOATS;
// COALESCED (tiled and generic variants, GPUs): a workgroup scans WG_FLOATS floats, invocation
// l the vec4s l, l + EPC_LOCAL, ... of them (consecutive invocations, consecutive vec4s); else
// (lanes8) every invocation its own PREP_FLOATS consecutive floats (lavapipe: a contiguous
// chunk per lane). The maximum does not depend on the layout.
layout(constant_id = 0) const bool COALESCED = false;
layout(std430, binding = 0) readonly buffer DY { float dy[]; };
layout(std430, binding = 0) readonly buffer DY4 { vec4 dy4[]; };
layout(std430, binding = 1) buffer Acc { uint acc[]; };

void main() {
  uint m = 0u;
  if (COALESCED) {
    const uint l = gl_LocalInvocationID.x;
    const uint b = (flat_invocation(EPC_LOCAL) - l) * PREP_FLOATS;  // the workgroup's WG_FLOATS floats
    if (b + WG_FLOATS <= pc.count) {
      [[unroll]] for (uint k = 0u; k < PREP_FLOATS / 4u; ++k) {
        const uvec4 u = floatBitsToUint(abs(dy4[b / 4u + k * EPC_LOCAL + l]));
        m = max(m, max(max(u.x, u.y), max(u.z, u.w)));
      }
    } else {
      for (uint i = b + l; i < min(b + WG_FLOATS, pc.count); i += EPC_LOCAL) m = max(m, floatBitsToUint(abs(dy[i])));
    }
  } else {
    const uint b = flat_invocation(EPC_LOCAL) * PREP_FLOATS;
    if (b + PREP_FLOATS <= pc.count) {
      [[unroll]] for (uint k = 0u; k < PREP_FLOATS / 4u; ++k) {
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
