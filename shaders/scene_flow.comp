#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// 3-D flow of the paper's eq. 2: M(p) = phi(p + F(p) | D_s(p + F(p))) - phi(p | D_t(p)), with
// phi(q | d) = d K^-1 h(q) and D_s(p + F(p)) given already sampled at p + F (depth_s_warped):
//   M = ds ((x + u - cx) / fx, (y + v - cy) / fy, 1) - dt ((x - cx) / fx, (y - cy) / fy, 1).
// depth_t [N,1,H,W], flow [N,2,H,W], depth_s_warped [N,1,H,W], K [N,4] -> M [N,3,H,W].
// Degenerate intrinsics (see geometry.glsl): M is NaN for the whole batch element; other
// non-finite inputs propagate by IEEE rules.
#include "geometry.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const uint GROUPS = 4;
layout(std430, binding = 0) readonly buffer DT { float dt[]; };
layout(std430, binding = 0) readonly buffer DT4 { vec4 dt4[]; };
layout(std430, binding = 1) readonly buffer F { float fl[]; };
layout(std430, binding = 1) readonly buffer F4 { vec4 fl4[]; };
layout(std430, binding = 2) readonly buffer DS { float dsw[]; };
layout(std430, binding = 2) readonly buffer DS4 { vec4 dsw4[]; };
layout(std430, binding = 3) readonly buffer K { vec4 kin[]; };
layout(std430, binding = 4) writeonly buffer M { float m[]; };
layout(std430, binding = 4) writeonly buffer M4 { vec4 m4[]; };
layout(push_constant) uniform Push { uint n, w, hw, chunks; } p;
void main() {
  uint b, first;
  if (!geo_chunk(flat_invocation(EPC_LOCAL), p.n, p.chunks, GROUPS, b, first)) return;
  const uint hw = p.hw;
  const bool fast = (hw & 3u) == 0u;
  const vec4 kk = kin[b];
  const bool kok = geo_intrinsics_ok(kk);
  const float ifx = 1.0 / kk.x, ify = 1.0 / kk.y;
  GeoWalk walk = geo_walk_begin(first, p.w);
  [[unroll]] for (uint g = 0u; g < GROUPS; ++g) {
    const uint i = first + 4u * g;
    if (i >= hw) break;
    const uvec4 lane = geo_lanes(i, hw);
    vec4 d_t, d_s, u, v, x, y;
    GEO_LOAD(d_t, dt, b * hw)
    GEO_LOAD(d_s, dsw, b * hw)
    GEO_LOAD(u, fl, b * 2u * hw)
    GEO_LOAD(v, fl, b * 2u * hw + hw)
    geo_walk_xy(walk, i, p.w, x, y);
    const vec4 ax = (x - kk.z) * ifx, ay = (y - kk.w) * ify;
    vec4 mx = d_s * (ax + u * ifx) - d_t * ax;
    vec4 my = d_s * (ay + v * ify) - d_t * ay;
    vec4 mz = d_s - d_t;
    if (!kok) mx = my = mz = vec4(geo_nan());
    const uint o = b * 3u * hw;
    GEO_STORE(m, o, mx)
    GEO_STORE(m, o + hw, my)
    GEO_STORE(m, o + 2u * hw, mz)
  }
}
