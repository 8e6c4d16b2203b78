#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
#extension GL_EXT_control_flow_attributes : require
// Resize backward as a gather (MODE 0 bilinear, 1 nearest): each invocation owns a run of 4
// consecutive inputs of one row and sums, in a fixed order (output rows, then columns), dy
// times the forward weight over the outputs that read them. Candidate outputs come from
// resize.glsl with a margin and are checked with the forward's own index rule, so the result
// is the exact transpose of the forward. No atomics: the same bits on every run.
#include "epc.glsl"
#include "tensor_io.glsl"
#include "resize.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const uint MODE = 0u;
EPC_INPUT(0, dy)
layout(std430, binding = 1) buffer DX { float dx[]; };

float wy_of(uint oy, uint iy) {
  if (MODE == 0u) return bilinear_weight(oy, iy, pc.sh, pc.H);
  return nearest_src(oy, pc.sh, pc.H, pc.H2) == iy ? 1.0 : 0.0;
}
float wx_of(uint ox, uint ix) {
  if (MODE == 0u) return bilinear_weight(ox, ix, pc.sw, pc.W);
  return nearest_src(ox, pc.sw, pc.W, pc.W2) == ix ? 1.0 : 0.0;
}

void main() {
  const uint t = flat_invocation(EPC_LOCAL);
  const uint run = t % pc.runs;
  const uint row = t / pc.runs;  // plane * H + iy
  if (row >= pc.planes * pc.H) return;
  const uint plane = row / pc.H, iy = row % pc.H;
  uint ylo, yhi;
  if (MODE == 0u) bilinear_candidates(iy, pc.sh, pc.H, pc.H2, ylo, yhi);
  else nearest_candidates(iy, pc.sh, pc.H, pc.H2, ylo, yhi);
  const uint out_base = plane * pc.H2 * pc.W2;
  [[unroll]] for (uint k = 0u; k < 4u; ++k) {
    const uint ix = run * 4u + k;
    if (ix >= pc.W) break;
    uint xlo, xhi;
    if (MODE == 0u) bilinear_candidates(ix, pc.sw, pc.W, pc.W2, xlo, xhi);
    else nearest_candidates(ix, pc.sw, pc.W, pc.W2, xlo, xhi);
    float g = 0.0;
    for (uint oy = ylo; oy <= yhi; ++oy) {
      const float wy = wy_of(oy, iy);
      if (wy == 0.0) continue;
      float s = 0.0;
      for (uint ox = xlo; ox <= xhi; ++ox) {
        const float wx = wx_of(ox, ix);
        if (wx != 0.0) s += wx * READ(dy, out_base + oy * pc.W2 + ox);
      }
      g += wy * s;
    }
    const uint i = row * pc.W + ix;
    dx[i] = pc.accumulate != 0u ? dx[i] + g : g;
  }
}
