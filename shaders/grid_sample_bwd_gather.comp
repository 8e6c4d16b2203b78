#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Image gradient of grid_sample / flow_warp as a gather, pass 4 of 4: every image pixel
// walks its list of (output pixel, weight) entries (grid_sample_bwd_count.comp, _scan.comp)
// and sums the contributions q = round(dy * w * 2^e) of CB channels at a time in 64-bit two's
// complement (a register pair with carry), exactly as the scatter path
// (grid_sample_bwd_image.comp) sums them with atomics: with M = max |dy| (the header that
// grid_sample_bwd_prep.comp wrote), e = 29 - floor(log2 M) (at most 126), so |q| <= 2^30.
// Integer sums do not depend on the order of the list, which the counting atomics choose:
// the result has the same bits on every run. dy comes pixel-major (grid_sample_bwd_transpose
// .comp): one entry's CB channels are CB / 4 vec4 loads. Then back to float as in
// grid_sample_bwd_convert.comp (one rounding); non-finite dy anywhere: NaN everywhere.
// Cost per entry and CB channels: CB / 4 + 1 loads and ~8 vector ops per channel, no atomics.
#include "epc.glsl"
#include "sample.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const uint CB = 8u;  // channels per pass over a list (multiple of 4)
layout(std430, binding = 0) readonly buffer Start { uint start[]; };  // N*H*W + 1 list starts
layout(std430, binding = 1) readonly buffer Ent { uvec2 ent[]; };
layout(std430, binding = 2) readonly buffer DYT4 { vec4 dyt4[]; };  // dy, pixel-major [N,P,CP]
layout(std430, binding = 3) readonly buffer Hdr { uint hdr[]; };
layout(std430, binding = 4) buffer DX { float dx[]; };

void main() {
  const uint t = flat_invocation(EPC_LOCAL);
  const uint hw = pc.H * pc.W, P = pc.Ho * pc.Wo, CQ = (pc.C + 3u) / 4u;
  if (t >= pc.N * hw) return;
  const uint n = t / hw, i = t % hw;
  const uint bits = hdr[pc.hdr];
  const bool nan = bits >= 0x7f800000u;
  const int e = bits == 0u ? 0 : min(29 - (int(bits >> 23u) - 127), 126);
  const float scale = ldexp(1.0, e), unscale = ldexp(1.0, -e);
  // An all-zero or non-finite dy: no list walking (empty range).
  const uint s = start[t], f = (bits == 0u || nan) ? s : start[t + 1u];
  for (uint c0 = 0u; c0 < pc.C; c0 += CB) {
    uint lo[CB], hi[CB];
    [[unroll]] for (uint j = 0u; j < CB; ++j) lo[j] = hi[j] = 0u;
    for (uint r = s; r < f; ++r) {
      const uvec2 en = ent[r];
      const float ws = uintBitsToFloat(en.y) * scale;  // exact: a power-of-two scaling
      vec4 d4[CB / 4u];
      [[unroll]] for (uint h = 0u; h < CB / 4u; ++h)  // past C: a repeat, never stored
        d4[h] = dyt4[(n * P + en.x) * CQ + min(c0 / 4u + h, CQ - 1u)];
      [[unroll]] for (uint j = 0u; j < CB; ++j) {
        const int q = int(roundEven(d4[j / 4u][j % 4u] * ws));
        const uint ql = uint(q), l = lo[j] + ql;
        hi[j] += (q < 0 ? 0xffffffffu : 0u) + (l < ql ? 1u : 0u);
        lo[j] = l;
      }
    }
    [[unroll]] for (uint j = 0u; j < CB; ++j) {
      if (c0 + j >= pc.C) break;
      uint l = lo[j], h = hi[j];
      const bool neg = (h & 0x80000000u) != 0u;
      if (neg) {  // negate the 64-bit value
        l = ~l + 1u;
        h = ~h + (l == 0u ? 1u : 0u);
      }
      const float mag = float(h) * 4294967296.0 + float(l);
      float v = (neg ? -mag : mag) * unscale;
      if (nan) v = uintBitsToFloat(0x7fc00000u);
      const uint k = (n * pc.C + c0 + j) * hw + i;
      dx[k] = pc.accumulate != 0u ? dx[k] + v : v;
    }
  }
}
