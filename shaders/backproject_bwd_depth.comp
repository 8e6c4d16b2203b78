#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// d depth (=, or += when accumulate) dot(d points, K^-1 h(p)); zero where the intrinsics
// are degenerate (see backproject.comp).
#include "geometry.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const uint GROUPS = 4;
layout(std430, binding = 0) readonly buffer K { vec4 k[]; };
layout(std430, binding = 1) readonly buffer DP { float dp[]; };
layout(std430, binding = 1) readonly buffer DP4 { vec4 dp4[]; };
layout(std430, binding = 2) buffer DD { float dd[]; };
layout(std430, binding = 2) buffer DD4 { vec4 dd4[]; };
layout(push_constant) uniform Push { uint n, w, hw, chunks, accumulate; } p;
void main() {
  uint b, first;
  if (!geo_chunk(flat_invocation(EPC_LOCAL), p.n, p.chunks, GROUPS, b, first)) return;
  const uint hw = p.hw;
  const bool fast = (hw & 3u) == 0u;
  const vec4 kk = k[b];
  const bool kok = geo_intrinsics_ok(kk);
  const float ifx = 1.0 / kk.x, ify = 1.0 / kk.y;
  const uint dout = b * hw, pin = b * 3u * hw;
  GeoWalk walk = geo_walk_begin(first, p.w);
  [[unroll]] for (uint g = 0u; g < GROUPS; ++g) {
    const uint i = first + 4u * g;
    if (i >= hw) break;
    const uvec4 lane = geo_lanes(i, hw);
    vec4 gx, gy, gz;
    GEO_LOAD(gx, dp, pin)
    GEO_LOAD(gy, dp, pin + hw)
    GEO_LOAD(gz, dp, pin + 2u * hw)
    vec4 x, y;
    geo_walk_xy(walk, i, p.w, x, y);
    vec4 gd = gx * ((x - kk.z) * ifx) + gy * ((y - kk.w) * ify) + gz;
    if (!kok) gd = vec4(0.0);
    GEO_STORE_ACC(dd, dout, gd, p.accumulate != 0u)
  }
}
