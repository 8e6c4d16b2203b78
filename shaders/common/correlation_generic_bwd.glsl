// Correlation backward, kernel variant generic: one gradient element (n, c, q) per
// invocation, plain global loads; shared by correlation_generic_bwd_a.comp (WRT_B false) and
// correlation_generic_bwd_b.comp (WRT_B true). Registers and summation order as in
// common/correlation_gpu.glsl (source-offset rows in order, columns in order within a row),
// so the same bits as the lanes8 and tiled kernels. Terms whose source pixel lies outside the
// image are skipped: they are products with 0 there, which add nothing to a sum that starts
// at +0.
#ifndef CORRELATION_GENERIC_BWD_GLSL
#define CORRELATION_GENERIC_BWD_GLSL
#include "epc.glsl"
#include "correlation_gpu.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(std430, binding = 0) readonly buffer G { float gr[]; };   // upstream gradient [N,K,H,W]
layout(std430, binding = 1) readonly buffer S { float src[]; };  // b (for da) or a (for db)
layout(std430, binding = 2) buffer DX { float dx[]; };

void main() {
  const uint i = flat_invocation(EPC_LOCAL);
  if (i >= pc.groups) return;
  const uint hw = pc.H * pc.W, q = i % hw, nc = i / hw, n = nc / pc.C;
  const int y = int(q / pc.W), x = int(q % pc.W);
  float s = 0.0;
  for (uint r = 0u; r < DD; ++r) {
    const int sy = y + int(r) - DMAX;
    if (sy < 0 || sy >= int(pc.H)) continue;
    float p = 0.0;
    for (uint e = 0u; e < DD; ++e) {
      const int sx = x + int(e) - DMAX;
      if (sx < 0 || sx >= int(pc.W)) continue;
      const uint so = uint(sy) * pc.W + uint(sx);
      const uint k = WRT_B ? (DD - 1u - r) * DD + (DD - 1u - e) : r * DD + e;
      const float gv = gr[(n * pc.K + k) * hw + (WRT_B ? so : q)] * pc.inv_c;
      p = fma(gv, src[nc * hw + so], p);
    }
    s += p;
  }
  dx[i] = pc.accumulate != 0u ? dx[i] + s : s;
}
#endif
