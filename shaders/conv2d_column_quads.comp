#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// conv2d forward for few output channels and rows a multiple of 4 long (the heads and the
// full-resolution decoder layers of DepthNet and MotionNet), lanes over quads of output columns.
// On lavapipe a texel fetch costs as much as some 30 FMAs whether it returns one float or four,
// so conv2d_pixel_lanes (one float per lane and tap column) is fetch-bound at 4-16 input
// channels. Here each invocation owns 4 consecutive output columns of R rows for OCN output
// channels and reads every input row it needs as QB aligned vec4 texels (RGBA32F view of x),
// and the weights of a channel as vec4s from the packed copy conv2d_pack_weights makes
// ([oc group][C][OCN*KH*KW rounded up to 4], zeros past OC): per input channel
// (R + KH - 1) * QB + OCN * KH * KW / 4 fetches for R * KH * KW * OCN * 4 FMAs. (Weights read
// one float at a time, from a storage or texel buffer, took half the time of the 6->4 layer.)
// Which element of the quads a tap reads is static: output column 4g + j, tap kx reads span
// element E + j * SW + kx * DW (E below).
// The sum of an output runs over c, then ky, then kx, as in conv2d_direct: the same bits.
#include "conv2d_push.glsl"
layout(local_size_x_id = 0) in;                // 8 * SG
layout(constant_id = 1) const uint OCN = 4u;   // output channels per invocation
layout(constant_id = 2) const uint R = 4u;     // output rows per invocation
layout(constant_id = 3) const uint KH_ = 3u;
layout(constant_id = 4) const uint KW_ = 3u;
layout(constant_id = 5) const uint SH_ = 1u;
layout(constant_id = 6) const uint SW_ = 1u;
layout(constant_id = 7) const uint IR = 6u;    // input rows of the tile: (R - 1) * SH + (KH - 1) * DH + 1
layout(constant_id = 8) const uint E = 3u;     // (-PW) mod 4: where input column 4g * SW - PW sits in its quad
layout(constant_id = 9) const uint QB = 3u;    // vec4 texels per input row: ceil((E + 3 SW + (KW - 1) DW + 1) / 4)
layout(constant_id = 10) const uint ACCUMULATE = 0u;
layout(constant_id = 11) const uint DH_ = 1u;
layout(constant_id = 12) const uint DW_ = 1u;
const uint KK = KH_ * KW_;
const uint WQ = (OCN * KK + 3u) / 4u;  // vec4s of weights per input channel

layout(binding = 0) uniform samplerBuffer src4;  // x [N,C,H,W] as RGBA32F (W a multiple of 4)
layout(binding = 1) uniform samplerBuffer w4;    // packed weights as RGBA32F: [OC / OCN][C][WQ]
layout(std430, binding = 2) readonly buffer Bias { float bias[]; };
layout(std430, binding = 3) buffer Out { vec4 dst4[]; };  // y [N,OC,OH,OW] (OW a multiple of 4)
layout(binding = 4) uniform samplerBuffer dst4_t;  // binding 3's tensor: the accumulating reads

int out_row(uint ir, uint ky) {  // the output row of the tile input row ir reaches through ky, or -1
  const int t = int(ir) - int(ky * DH_);
  return t >= 0 && t % int(SH_) == 0 && t / int(SH_) < int(R) ? t / int(SH_) : -1;
}
bool row_used(uint ir) {
  bool used = false;
  [[unroll]] for (uint ky = 0u; ky < KH_; ++ky) used = used || out_row(ir, ky) >= 0;
  return used;
}

void main() {
  const uint quads = pc.OW / 4u;
  const uint g = gl_GlobalInvocationID.x;  // output column quad
  if (g >= quads) return;
  const uint oc_groups = (pc.OC + OCN - 1u) / OCN;
  const uint n = pc.n0 + gl_WorkGroupID.z / oc_groups;
  const uint oc_group = gl_WorkGroupID.z % oc_groups, oc0 = oc_group * OCN;
  const uint oy0 = gl_WorkGroupID.y * R;
  const int iy0 = int(oy0 * SH_) - pc.PH;
  // Input quad of span element 0; exact, as 4 * g * SW - PW - E is a multiple of 4.
  const int q0 = (int(4u * g * SW_) - pc.PW - int(E)) / 4;
  const int row_quads = int(pc.W / 4u);

  float acc[OCN * R * 4];
  [[unroll]] for (uint i = 0u; i < OCN * R * 4u; ++i) acc[i] = 0.0;
  for (uint c = 0u; c < pc.C; ++c) {
    float wv[WQ * 4u];
    [[unroll]] for (uint q = 0u; q < WQ; ++q) {
      const vec4 v = texelFetch(w4, int((oc_group * pc.C + c) * WQ + q));
      [[unroll]] for (uint e = 0u; e < 4u; ++e) wv[4u * q + e] = v[e];
    }
    const int cbase = int((n * pc.C + c) * pc.H) * row_quads;
    [[unroll]] for (uint ir = 0u; ir < IR; ++ir) {
      if (!row_used(ir)) continue;
      const int iy = iy0 + int(ir);
      const bool row_ok = iy >= 0 && iy < int(pc.H);
      float xs[QB * 4];
      [[unroll]] for (uint q = 0u; q < QB; ++q) {
        const int bq = q0 + int(q);
        const bool ok = row_ok && bq >= 0 && bq < row_quads;
        const vec4 v = texelFetch(src4, ok ? cbase + iy * row_quads + bq : 0);
        [[unroll]] for (uint e = 0u; e < 4u; ++e) xs[4u * q + e] = ok ? v[e] : 0.0;
      }
      [[unroll]] for (uint ky = 0u; ky < KH_; ++ky) {
        const int r = out_row(ir, ky);
        if (r < 0) continue;
        [[unroll]] for (uint kx = 0u; kx < KW_; ++kx)
          [[unroll]] for (uint o = 0u; o < OCN; ++o)
            [[unroll]] for (uint j = 0u; j < 4u; ++j)
              acc[(o * R + uint(r)) * 4u + j] += wv[o * KK + ky * KW_ + kx] * xs[E + j * SW_ + kx * DW_];
      }
    }
  }

  [[unroll]] for (uint o = 0u; o < OCN; ++o) {
    const uint oc = oc0 + o;
    if (oc >= pc.OC) continue;
    const float b = (pc.flags & CONV_HAS_BIAS) != 0u ? bias[oc] : 0.0;
    [[unroll]] for (uint r = 0u; r < R; ++r) {
      const uint oy = oy0 + r;
      if (oy >= pc.OH) continue;
      const uint at = ((n * pc.OC + oc) * pc.OH + oy) * quads + g;
      vec4 v = vec4(acc[(o * R + r) * 4u], acc[(o * R + r) * 4u + 1u], acc[(o * R + r) * 4u + 2u],
                    acc[(o * R + r) * 4u + 3u]) + b;
      if (ACCUMULATE != 0u) v += texelFetch(dst4_t, int(at));
      dst4[at] = vec4(conv_activate(v.x), conv_activate(v.y), conv_activate(v.z), conv_activate(v.w));
    }
  }
}
