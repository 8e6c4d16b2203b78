#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// points = phi(p | D) = D(p) K^-1 h(p), h(p) = (x, y, 1), pixel centres at integers:
//   X = D (x - cx) / fx, Y = D (y - cy) / fy, Z = D.
// depth [N,1,H,W], intrinsics [N,4] = (fx, fy, cx, cy) -> points [N,3,H,W].
// Degenerate intrinsics (fx or fy zero, any entry non-finite): every point of that batch
// element is NaN. Non-finite depth propagates by IEEE rules.
#include "geometry.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const uint GROUPS = 4;
layout(std430, binding = 0) readonly buffer D { float d[]; };
layout(std430, binding = 0) readonly buffer D4 { vec4 d4[]; };
layout(std430, binding = 1) readonly buffer K { vec4 k[]; };
layout(std430, binding = 2) writeonly buffer P { float pt[]; };
layout(std430, binding = 2) writeonly buffer P4 { vec4 pt4[]; };
layout(push_constant) uniform Push { uint n, w, hw, chunks; } p;
void main() {
  uint b, first;
  if (!geo_chunk(flat_invocation(EPC_LOCAL), p.n, p.chunks, GROUPS, b, first)) return;
  const uint hw = p.hw;
  const bool fast = (hw & 3u) == 0u;
  const vec4 kk = k[b];
  const bool kok = geo_intrinsics_ok(kk);
  const float ifx = 1.0 / kk.x, ify = 1.0 / kk.y;
  const uint din = b * hw, pout = b * 3u * hw;
  GeoWalk walk = geo_walk_begin(first, p.w);
  [[unroll]] for (uint g = 0u; g < GROUPS; ++g) {
    const uint i = first + 4u * g;
    if (i >= hw) break;
    const uvec4 lane = geo_lanes(i, hw);
    vec4 dv;
    GEO_LOAD(dv, d, din)
    vec4 x, y;
    geo_walk_xy(walk, i, p.w, x, y);
    vec4 X = dv * ((x - kk.z) * ifx), Y = dv * ((y - kk.w) * ify), Z = dv;
    if (!kok) X = Y = Z = vec4(geo_nan());
    GEO_STORE(pt, pout, X)
    GEO_STORE(pt, pout + hw, Y)
    GEO_STORE(pt, pout + 2u * hw, Z)
  }
}
