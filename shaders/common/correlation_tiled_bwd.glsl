// Correlation backward, shared-memory tiles, any subgroup size; shared by
// correlation_tiled_bwd_a.comp (WRT_B false: window of b) and correlation_tiled_bwd_b.comp
// (WRT_B true: window of a). Register layout and summation order in
// common/correlation_gpu.glsl, tiles in common/correlation_tiled.glsl. The window is the
// whole reach of the tile (TH + 2d rows, TW + 2d columns per channel); the (2d+1)^2
// gradient terms of an invocation's pixel do not depend on the channel: loaded once into
// registers when NRC == 1 (d <= 4 with the C++ side's RB), else RB rows at a time, again for
// every channel (global loads that hit the cache; d > 4 is not the PWC-Net case).
#ifndef CORRELATION_TILED_BWD_GLSL
#define CORRELATION_TILED_BWD_GLSL
#include "correlation_tiled.glsl"
layout(std430, binding = 0) readonly buffer G { float gr[]; };   // upstream gradient [N,K,H,W]
layout(std430, binding = 1) readonly buffer S { float src[]; };  // b (for da) or a (for db)
layout(std430, binding = 2) buffer DX { float dx[]; };
const uint NRC = (DD + RB - 1u) / RB;  // row chunks
const uint WR = TH + 2u * D;
shared float win[CC * WR * WW];

// Registers gw[r * DD + e] = the term of source offset row rc * RB + r, column e (see
// common/correlation_gpu.glsl); zero outside the image and past the last row.
#define CORR_TILED_LOAD_G(rc)                                                                    \
  [[unroll]] for (uint r = 0u; r < RB; ++r)                                                      \
    [[unroll]] for (uint e = 0u; e < DD; ++e) {                                                  \
      const uint er = (rc) * RB + r;                                                             \
      int gy = int(y), gx = int(x);                                                              \
      uint k = er * DD + e;                                                                      \
      if (WRT_B) {                                                                               \
        gy += int(er) - DMAX;                                                                    \
        gx += int(e) - DMAX;                                                                     \
        k = (DD - 1u - er) * DD + (DD - 1u - e);                                                 \
      }                                                                                          \
      const bool ok = inside && er < DD && gy >= 0 && gy < int(pc.H) && gx >= 0 && gx < int(pc.W); \
      const float v = gr[ok ? (n * pc.K + k) * hw + uint(gy) * pc.W + uint(gx) : 0u];             \
      gw[r * DD + e] = ok ? v * pc.inv_c : 0.0;                                                  \
    }

void main() {
  const uint g = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
  if (g >= pc.groups) return;  // the whole workgroup
  CORR_TILED_PIXEL(g)
  const int wy0 = int(yt * TH) - DMAX, wx0 = int(xt * TW) - DMAX;

  float gw[RB * DD];
  if (NRC == 1u) { CORR_TILED_LOAD_G(0u) }
  for (uint c0 = 0u; c0 < pc.C; c0 += CC) {
    barrier();
    CORR_TILED_LOAD(src, win, WR, n, c0, wy0, wx0, lid)
    barrier();
    const uint nc = min(CC, pc.C - c0);
    for (uint cc = 0u; cc < nc; ++cc) {
      float s = 0.0;
      for (uint rc = 0u; rc < NRC; ++rc) {
        if (NRC > 1u) { CORR_TILED_LOAD_G(rc) }  // large d: reloaded (cached) per channel
        const uint wb = (cc * WR + ly + rc * RB) * WW + lx;
        [[unroll]] for (uint r = 0u; r < RB; ++r) {
          if (rc * RB + r >= DD) break;  // the last row chunk of a d that RB does not divide
          float p = 0.0;  // one source-offset row, columns in order
          [[unroll]] for (uint e = 0u; e < DD; ++e) p = fma(gw[r * DD + e], win[wb + r * WW + e], p);
          s += p;
        }
      }
      if (!inside) continue;
      const uint i = (n * pc.C + c0 + cc) * hw + q;
      dx[i] = pc.accumulate != 0u ? dx[i] + s : s;
    }
  }
}
#endif
