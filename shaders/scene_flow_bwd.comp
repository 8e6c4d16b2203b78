#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Gradients of scene_flow.comp, one pass for whichever of the three inputs want one
// (specialization constants; an unwanted output's binding holds a wanted one, never written through it):
//   d depth_t = -dot(dM, K^-1 h(p)),  d depth_s_warped = dot(dM, K^-1 h(p + F)),
//   d flow = (dM_x ds / fx, dM_y ds / fy).
// Each output is written, or added to when its accumulate bit is set. Zero where the
// intrinsics are degenerate.
#include "geometry.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const uint GROUPS = 4;
layout(constant_id = 1) const bool WANT_DT = true;
layout(constant_id = 2) const bool WANT_F = true;
layout(constant_id = 3) const bool WANT_DS = true;
layout(std430, binding = 0) readonly buffer F { float fl[]; };
layout(std430, binding = 0) readonly buffer F4 { vec4 fl4[]; };
layout(std430, binding = 1) readonly buffer DS { float dsw[]; };
layout(std430, binding = 1) readonly buffer DS4 { vec4 dsw4[]; };
layout(std430, binding = 2) readonly buffer K { vec4 kin[]; };
layout(std430, binding = 3) readonly buffer DM { float dm[]; };
layout(std430, binding = 3) readonly buffer DM4 { vec4 dm4[]; };
layout(std430, binding = 4) buffer GDT { float gdt[]; };
layout(std430, binding = 4) buffer GDT4 { vec4 gdt4[]; };
layout(std430, binding = 5) buffer GF { float gf[]; };
layout(std430, binding = 5) buffer GF4 { vec4 gf4[]; };
layout(std430, binding = 6) buffer GDS { float gds[]; };
layout(std430, binding = 6) buffer GDS4 { vec4 gds4[]; };
// accumulate: bit 0 depth_t, bit 1 flow, bit 2 depth_s_warped.
layout(push_constant) uniform Push { uint n, w, hw, chunks, accumulate; } p;
void main() {
  uint b, first;
  if (!geo_chunk(flat_invocation(EPC_LOCAL), p.n, p.chunks, GROUPS, b, first)) return;
  const uint hw = p.hw;
  const bool fast = (hw & 3u) == 0u;
  const vec4 kk = kin[b];
  const bool kok = geo_intrinsics_ok(kk);
  const float ifx = 1.0 / kk.x, ify = 1.0 / kk.y;
  const vec4 zero = vec4(0.0);
  GeoWalk walk = geo_walk_begin(first, p.w);
  [[unroll]] for (uint g = 0u; g < GROUPS; ++g) {
    const uint i = first + 4u * g;
    if (i >= hw) break;
    const uvec4 lane = geo_lanes(i, hw);
    vec4 gx, gy, gz, x, y;
    GEO_LOAD(gx, dm, b * 3u * hw)
    GEO_LOAD(gy, dm, b * 3u * hw + hw)
    GEO_LOAD(gz, dm, b * 3u * hw + 2u * hw)
    gx *= ifx;
    gy *= ify;
    geo_walk_xy(walk, i, p.w, x, y);
    const vec4 ax = x - kk.z, ay = y - kk.w;
    // Degenerate intrinsics: every gradient is 0 (a select, so NaN upstream gradients too).
    if (WANT_DT) GEO_STORE_ACC(gdt, b * hw, kok ? -(gx * ax + gy * ay + gz) : zero, (p.accumulate & 1u) != 0u)
    if (WANT_F || WANT_DS) {
      vec4 d_s;
      GEO_LOAD(d_s, dsw, b * hw)
      if (WANT_F) {
        GEO_STORE_ACC(gf, b * 2u * hw, kok ? gx * d_s : zero, (p.accumulate & 2u) != 0u)
        GEO_STORE_ACC(gf, b * 2u * hw + hw, kok ? gy * d_s : zero, (p.accumulate & 2u) != 0u)
      }
      if (WANT_DS) {
        vec4 u, v;
        GEO_LOAD(u, fl, b * 2u * hw)
        GEO_LOAD(v, fl, b * 2u * hw + hw)
        GEO_STORE_ACC(gds, b * hw, kok ? gx * (ax + u) + gy * (ay + v) + gz : zero, (p.accumulate & 4u) != 0u)
      }
    }
  }
}
