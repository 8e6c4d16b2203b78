#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// V = clamp(range, 0, 1) from the fixed-point range map of visibility_splat.comp:
// V = 1 where the sum wrapped (WRAP: acc [N,2,H,W] with the wrap flags in plane 1), else
// min(sum * 2^-16, 1) (exact: sums below 2^16 are exact multiples of 2^-16 in float).
#include "geometry.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const uint GROUPS = 4;
layout(constant_id = 1) const bool WRAP = true;
layout(std430, binding = 0) readonly buffer A { uint acc[]; };
layout(std430, binding = 0) readonly buffer A4 { uvec4 acc4[]; };
layout(std430, binding = 1) writeonly buffer V { float vis[]; };
layout(std430, binding = 1) writeonly buffer V4 { vec4 vis4[]; };
layout(push_constant) uniform Push { uint n, w, hw, chunks; } p;
void main() {
  uint b, first;
  if (!geo_chunk(flat_invocation(EPC_LOCAL), p.n, p.chunks, GROUPS, b, first)) return;
  const uint hw = p.hw;
  const bool fast = (hw & 3u) == 0u;
  const uint sums = b * (WRAP ? 2u : 1u) * hw, wraps = sums + hw;
  [[unroll]] for (uint g = 0u; g < GROUPS; ++g) {
    const uint i = first + 4u * g;
    if (i >= hw) break;
    const uvec4 lane = geo_lanes(i, hw);
    uvec4 s, wr = uvec4(0u);
    if (fast) {
      s = acc4[(sums + i) >> 2u];
      if (WRAP) wr = acc4[(wraps + i) >> 2u];
    } else {
      s = uvec4(acc[sums + lane.x], acc[sums + lane.y], acc[sums + lane.z], acc[sums + lane.w]);
      if (WRAP) wr = uvec4(acc[wraps + lane.x], acc[wraps + lane.y], acc[wraps + lane.z], acc[wraps + lane.w]);
    }
    const vec4 r = mix(min(vec4(s) * (1.0 / 65536.0), vec4(1.0)), vec4(1.0), notEqual(wr, uvec4(0u)));
    GEO_STORE(vis, b * hw, r)
  }
}
