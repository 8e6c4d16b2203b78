// The body of conv2d_direct.comp and conv2d_direct_texel.comp (see there); the including shader
// declares bindings 0 (x or dy) and 1 (weights) and the loads LOAD_SRC(i), LOAD_W(i), and may
// define LOAD_DST(i), the accumulating epilogue's read of the output (default: binding 3).
#include "conv2d_push.glsl"
layout(local_size_x_id = 0) in;
layout(constant_id = 1) const uint Q = 2;    // groups of 8 output channels per invocation
layout(constant_id = 2) const uint R = 4;    // output rows per invocation
layout(constant_id = 3) const uint P = 16;   // output pixels per row per invocation
layout(constant_id = 4) const uint KH_ = 3;
layout(constant_id = 5) const uint KW_ = 3;
layout(constant_id = 6) const uint SH_ = 1;
layout(constant_id = 7) const uint SW_ = 1;
layout(constant_id = 8) const uint DH_ = 1;
layout(constant_id = 9) const uint DW_ = 1;
layout(constant_id = 10) const uint SG = 4;   // subgroups per workgroup (local size = 8 * SG)
layout(constant_id = 11) const uint MODE = 0u;
layout(constant_id = 12) const uint IR = 6u;  // input tile rows
layout(constant_id = 13) const uint IC = 18u; // input tile columns
layout(constant_id = 14) const uint E0H = 0u; // MODE 1 tap offsets (see above)
layout(constant_id = 15) const uint E0W = 0u;
// Add to the output instead of overwriting it. A specialization constant rather than a flag:
// the read-modify-write of every accumulator doubles the unrolled epilogue, which only the
// pipelines that accumulate should pay for in compile time.
layout(constant_id = 16) const uint ACCUMULATE = 0u;
const uint KK = KH_ * KW_;
const uint NS = (IC + 7u) / 8u;  // 8-pixel segments per input tile row

layout(std430, binding = 2) readonly buffer Bias { float bias[]; };
layout(std430, binding = 3) buffer Out { float dst[]; };          // y (MODE 0) or dx (MODE 1)
#ifndef LOAD_DST
#define LOAD_DST(i) dst[i]
#endif

// Input tile row (column) that output row r (column p) reads through tap k, or -1.
int tap_row(uint r, uint k) {
  if (MODE == 0u) return int(r * SH_ + k * DH_);
  uint t = r + E0H - k * DH_;
  return t % SH_ == 0u ? int(t / SH_) : -1;
}
int tap_col(uint p, uint k) {
  if (MODE == 0u) return int(p * SW_ + k * DW_);
  uint t = p + E0W - k * DW_;
  return t % SW_ == 0u ? int(t / SW_) : -1;
}
bool row_used(uint ir) {
  bool used = false;
  [[unroll]] for (uint r = 0u; r < R; ++r)
    [[unroll]] for (uint ky = 0u; ky < KH_; ++ky) used = used || tap_row(r, ky) == int(ir);
  return used;
}

void main() {
  const uint in_c = MODE == 0u ? pc.C : pc.OC, in_h = MODE == 0u ? pc.H : pc.OH, in_w = MODE == 0u ? pc.W : pc.OW;
  const uint out_c = MODE == 0u ? pc.OC : pc.C, out_h = MODE == 0u ? pc.OH : pc.H, out_w = MODE == 0u ? pc.OW : pc.W;
  const uint lane = gl_SubgroupInvocationID;
  const uint ocwgs = (out_c + 8u * Q * SG - 1u) / (8u * Q * SG);
  const uint n = pc.n0 + gl_WorkGroupID.z / ocwgs;
  const uint obase = ((gl_WorkGroupID.z % ocwgs) * SG + gl_SubgroupID) * 8u * Q;
  const uint oy0 = gl_WorkGroupID.y * R, ox0 = gl_WorkGroupID.x * P;
  int iy0, ix0;
  if (MODE == 0u) {
    iy0 = int(oy0 * SH_) - pc.PH;
    ix0 = int(ox0 * SW_) - pc.PW;
  } else {
    iy0 = int(oy0 / SH_) + (pc.PH - int(E0H)) / int(SH_);
    ix0 = int(ox0 / SW_) + (pc.PW - int(E0W)) / int(SW_);
  }
  // Weight of (output channel o, input channel i, tap t) is w[o*ostride + i*istride + t].
  const uint ostride = MODE == 0u ? in_c * KK : KK, istride = MODE == 0u ? KK : out_c * KK;
  uint woff[Q];
  [[unroll]] for (uint q = 0u; q < Q; ++q) woff[q] = min(obase + q * 8u + lane, out_c - 1u) * ostride;

  float acc[Q * R * P];
  [[unroll]] for (uint i = 0u; i < Q * R * P; ++i) acc[i] = 0.0;
  const uint in_hw = in_h * in_w;
  for (uint c = 0u; c < in_c; ++c) {
    float wv[Q * KK];
    [[unroll]] for (uint q = 0u; q < Q; ++q)
      [[unroll]] for (uint t = 0u; t < KK; ++t) wv[q * KK + t] = LOAD_W(woff[q] + c * istride + t);
    const uint cbase = (n * in_c + c) * in_hw;
    [[unroll]] for (uint ir = 0u; ir < IR; ++ir) {
      if (!row_used(ir)) continue;
      const int iy = iy0 + int(ir);
      const bool row_ok = iy >= 0 && iy < int(in_h);
      float seg[NS];
      [[unroll]] for (uint s = 0u; s < NS; ++s) {
        const int ix = ix0 + int(s * 8u + lane);
        const bool ok = row_ok && ix >= 0 && ix < int(in_w);
        const float v = LOAD_SRC(ok ? cbase + uint(iy) * in_w + uint(ix) : 0u);
        seg[s] = ok ? v : 0.0;
      }
      float xb[IC];
      [[unroll]] for (uint i = 0u; i < IC; ++i) xb[i] = subgroupShuffle(seg[i / 8u], i % 8u);
      [[unroll]] for (uint ky = 0u; ky < KH_; ++ky)
        [[unroll]] for (uint r = 0u; r < R; ++r) {
          if (tap_row(r, ky) != int(ir)) continue;
          [[unroll]] for (uint kx = 0u; kx < KW_; ++kx)
            [[unroll]] for (uint p = 0u; p < P; ++p) {
              const int col = tap_col(p, kx);
              if (col < 0) continue;
              [[unroll]] for (uint q = 0u; q < Q; ++q)
                acc[(q * R + r) * P + p] += wv[q * KK + ky * KW_ + kx] * xb[col];
            }
        }
    }
  }

  [[unroll]] for (uint q = 0u; q < Q; ++q) {
    const uint o = obase + q * 8u + lane;
    if (o >= out_c) continue;
    const float b = (pc.flags & CONV_HAS_BIAS) != 0u ? bias[o] : 0.0;
    [[unroll]] for (uint r = 0u; r < R; ++r) {
      const uint oy = oy0 + r;
      if (oy >= out_h) continue;
      const uint base = ((n * out_c + o) * out_h + oy) * out_w;
      [[unroll]] for (uint p = 0u; p < P; ++p) {
        const uint ox = ox0 + p;
        if (ox >= out_w) continue;
        float v = acc[(q * R + r) * P + p] + b;
        if (ACCUMULATE != 0u) v += LOAD_DST(base + ox);
        dst[base + ox] = conv_activate(v);
      }
    }
  }
}
