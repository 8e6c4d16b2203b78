#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Correlation forward, shared-memory tiles, any subgroup size (common/correlation_tiled.glsl).
// Workgroup g = (tile, pass): pass p computes displacement rows p * RB .. p * RB + RB - 1 for
// every channel; its window of b is TH + RB - 1 rows of TW + 2d columns per channel.
#include "correlation_tiled.glsl"
layout(std430, binding = 0) readonly buffer A { float a[]; };
layout(std430, binding = 1) readonly buffer B { float b[]; };
layout(std430, binding = 2) writeonly buffer Out { float o[]; };
const uint NPASS = (DD + RB - 1u) / RB;
const uint WR = TH + RB - 1u;
shared float win[CC * WR * WW];

void main() {
  const uint g = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
  if (g >= pc.groups) return;  // the whole workgroup: no barrier is left half-reached
  const uint pass = g % NPASS;
  CORR_TILED_PIXEL(g / NPASS)
  const uint r0 = pass * RB;
  const int wy0 = int(yt * TH + r0) - DMAX, wx0 = int(xt * TW) - DMAX;

  float acc[RB * DD];
  [[unroll]] for (uint i = 0u; i < RB * DD; ++i) acc[i] = 0.0;
  for (uint c0 = 0u; c0 < pc.C; c0 += CC) {
    barrier();  // every invocation is done with the previous chunk's window
    CORR_TILED_LOAD(b, win, WR, n, c0, wy0, wx0, lid)
    barrier();
    const uint nc = min(CC, pc.C - c0);
    for (uint cc = 0u; cc < nc; ++cc) {
      const float av0 = a[(n * pc.C + c0 + cc) * hw + q];
      const float av = inside ? av0 : 0.0;
      const uint wb = (cc * WR + ly) * WW + lx;
      [[unroll]] for (uint r = 0u; r < RB; ++r)
        [[unroll]] for (uint e = 0u; e < DD; ++e) acc[r * DD + e] = fma(av, win[wb + r * WW + e], acc[r * DD + e]);
    }
  }
  if (!inside) return;
  [[unroll]] for (uint r = 0u; r < RB; ++r) {
    if (r0 + r >= DD) break;  // the last pass of a d that RB does not divide
    [[unroll]] for (uint e = 0u; e < DD; ++e)
      o[(n * pc.K + (r0 + r) * DD + e) * hw + q] = acc[r * DD + e] * pc.inv_c;
  }
}
