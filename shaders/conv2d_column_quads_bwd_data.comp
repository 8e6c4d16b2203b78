#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// conv2d input gradient (conv_transpose2d's forward) for few input channels C and rows of
// 4-multiples: dx[n,c,iy,ix] = sum over oc, ky, kx of dy[n,oc,oy,ox] * w[oc,c,ky,kx] where
// iy = oy*SH - PH + ky and ix = ox*SW - PW + kx. conv2d_column_quads' layout turned around
// (see there for why): each invocation owns BW = 4*SW consecutive dx columns of R rows for OCN
// channels and reads every dy row it needs as QB aligned vec4 texels, the weights of a dy channel
// as vec4s packed by conv2d_pack_weights ([c group][OC][OCN*KH*KW rounded up to 4]). With the
// block BW*g, the dy column tap kx of dx column BW*g + j reads is 4g + (j + PW - kx) / SW (where
// SW divides j + PW - kx), a static place in the span that starts at quad g + floor(OFF / 4).
// The sum of an output runs over oc, then dy rows upwards, then kx, as in conv2d_direct's
// transposed mode: the same bits.
#include "conv2d_push.glsl"
layout(local_size_x_id = 0) in;                // 8 * SG
layout(constant_id = 1) const uint OCN = 4u;   // dx channels per invocation
layout(constant_id = 2) const uint R = 8u;     // dx rows per invocation (a multiple of SH)
layout(constant_id = 3) const uint KH_ = 4u;
layout(constant_id = 4) const uint KW_ = 4u;
layout(constant_id = 5) const uint SH_ = 2u;
layout(constant_id = 6) const uint SW_ = 2u;
layout(constant_id = 7) const int OFFH = -1;   // floor((PH - KH + 1) / SH): first dy row of the tile, relative
layout(constant_id = 8) const uint IR = 5u;    // dy rows of the tile: (R - 1 + PH) / SH - OFFH + 1
layout(constant_id = 9) const int OFFW = -1;   // floor((PW - KW + 1) / SW): first dy column, relative to 4g
layout(constant_id = 10) const uint QB = 2u;   // vec4 texels per dy row
layout(constant_id = 11) const uint ACCUMULATE = 0u;
layout(constant_id = 12) const uint PH_ = 1u;  // padding, here a constant: which taps reach a row is static
layout(constant_id = 13) const uint PW_ = 1u;
layout(constant_id = 14) const uint EW = 3u;   // OFFW mod 4: where the first dy column sits in its quad
layout(constant_id = 15) const int QOFF = -1;  // (OFFW - EW) / 4: the span's first quad, relative to g
const uint KK = KH_ * KW_;
const uint BW = 4u * SW_;                       // dx columns per invocation
const uint WQ = (OCN * KK + 3u) / 4u;          // vec4s of weights per dy channel
const int SHIFT = 64;                           // keeps the operands of % and / below non-negative

layout(binding = 0) uniform samplerBuffer src4;  // dy [N,OC,OH,OW] as RGBA32F (OW a multiple of 4)
layout(binding = 1) uniform samplerBuffer w4;    // packed weights as RGBA32F
layout(std430, binding = 2) buffer Out { vec4 dst4[]; };  // dx [N,C,H,W] (W a multiple of 4)
layout(binding = 3) uniform samplerBuffer dst4_t;  // binding 2's tensor: the accumulating reads

// The tile's dy row (column) that dx row r (column j) reads through tap k, or -1.
int dy_row(uint r, uint k) {
  const int t = int(r + PH_) - int(k) + SHIFT * int(SH_);
  return t % int(SH_) == 0 ? t / int(SH_) - SHIFT - OFFH : -1;
}
int dy_col(uint j, uint k) {
  const int t = int(j + PW_) - int(k) + SHIFT * int(SW_);
  return t % int(SW_) == 0 ? t / int(SW_) - SHIFT - OFFW + int(EW) : -1;
}
bool row_used(uint ir) {
  bool used = false;
  [[unroll]] for (uint r = 0u; r < R; ++r)
    [[unroll]] for (uint ky = 0u; ky < KH_; ++ky) used = used || dy_row(r, ky) == int(ir);
  return used;
}

void main() {
  const uint blocks = pc.W / BW;  // whole blocks; the op takes this kernel only when BW divides W
  const uint g = gl_GlobalInvocationID.x;
  if (g >= blocks) return;
  const uint c_groups = (pc.C + OCN - 1u) / OCN;
  const uint n = pc.n0 + gl_WorkGroupID.z / c_groups;
  const uint c_group = gl_WorkGroupID.z % c_groups, c0 = c_group * OCN;
  const uint iy0 = gl_WorkGroupID.y * R;
  const int oy0 = int(iy0 / SH_) + OFFH;
  const int qb0 = int(g) + QOFF;  // dy quad of span element 0
  const int row_quads = int(pc.OW / 4u);

  float acc[OCN * R * BW];
  [[unroll]] for (uint i = 0u; i < OCN * R * BW; ++i) acc[i] = 0.0;
  for (uint oc = 0u; oc < pc.OC; ++oc) {
    float wv[WQ * 4u];
    [[unroll]] for (uint q = 0u; q < WQ; ++q) {
      const vec4 v = texelFetch(w4, int((c_group * pc.OC + oc) * WQ + q));
      [[unroll]] for (uint e = 0u; e < 4u; ++e) wv[4u * q + e] = v[e];
    }
    const int cbase = int((n * pc.OC + oc) * pc.OH) * row_quads;
    [[unroll]] for (uint ir = 0u; ir < IR; ++ir) {
      if (!row_used(ir)) continue;
      const int oy = oy0 + int(ir);
      const bool row_ok = oy >= 0 && oy < int(pc.OH);
      float ys[QB * 4];
      [[unroll]] for (uint q = 0u; q < QB; ++q) {
        const int bq = qb0 + int(q);
        const bool ok = row_ok && bq >= 0 && bq < row_quads;
        const vec4 v = texelFetch(src4, ok ? cbase + oy * row_quads + bq : 0);
        [[unroll]] for (uint e = 0u; e < 4u; ++e) ys[4u * q + e] = ok ? v[e] : 0.0;
      }
      [[unroll]] for (uint r = 0u; r < R; ++r)
        [[unroll]] for (uint ky = 0u; ky < KH_; ++ky) {
          if (dy_row(r, ky) != int(ir)) continue;
          [[unroll]] for (uint kx = 0u; kx < KW_; ++kx)
            [[unroll]] for (uint j = 0u; j < BW; ++j) {
              const int col = dy_col(j, kx);
              if (col < 0) continue;
              [[unroll]] for (uint o = 0u; o < OCN; ++o)
                acc[(o * R + r) * BW + j] += wv[o * KK + ky * KW_ + kx] * ys[col];
            }
        }
    }
  }

  [[unroll]] for (uint o = 0u; o < OCN; ++o) {
    const uint c = c0 + o;
    if (c >= pc.C) continue;
    [[unroll]] for (uint r = 0u; r < R; ++r) {
      const uint iy = iy0 + r;
      if (iy >= pc.H) continue;
      [[unroll]] for (uint b = 0u; b < BW / 4u; ++b) {
        const uint at = ((n * pc.C + c) * pc.H + iy) * (pc.W / 4u) + g * (BW / 4u) + b;
        vec4 v = vec4(acc[(o * R + r) * BW + 4u * b], acc[(o * R + r) * BW + 4u * b + 1u],
                      acc[(o * R + r) * BW + 4u * b + 2u], acc[(o * R + r) * BW + 4u * b + 3u]);
        if (ACCUMULATE != 0u) v += texelFetch(dst4_t, int(at));
        dst4[at] = v;
      }
    }
  }
}
