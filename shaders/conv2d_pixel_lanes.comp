#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#extension GL_KHR_shader_subgroup_basic : require
// conv2d forward for few output channels (OC <= 4: the flow, disparity and mask heads and the
// last layers of the mask decoder) on 8-lane subgroups, lanes over output columns:
// conv2d_direct puts 8 output channels on the lanes and would leave 4-7 of them idle here.
// Lane l of an invocation computes columns ox0 + l + 8j (j < PJ) of R output rows for all
// OCN output channels. Per input channel it loads the OCN x KH x KW weights (the same for
// every lane) and, per input row and tap column, one texel per lane and column group, each
// used by every output channel and row it reaches: R*KH*KW*OCN*PJ FMAs, all of them useful.
// The sum of an output runs over c, then ky, then kx, as in conv2d_direct: the same bits.
// Input and weights are R32F uniform texel buffers (on lavapipe an 8-lane texel fetch is one
// gather, a storage-buffer load a per-lane loop); the op falls back to conv2d_direct for
// tensors past the texel limits.
#include "conv2d_push.glsl"
layout(local_size_x_id = 0) in;               // 8 * SG
layout(constant_id = 1) const uint OCN = 2u;  // output channels (all of them)
layout(constant_id = 2) const uint R = 8u;    // output rows per invocation
layout(constant_id = 3) const uint PJ = 2u;   // output columns per lane, 8 apart
layout(constant_id = 4) const uint KH_ = 3u;
layout(constant_id = 5) const uint KW_ = 3u;
layout(constant_id = 6) const uint SH_ = 1u;
layout(constant_id = 7) const uint SW_ = 1u;
layout(constant_id = 8) const uint DH_ = 1u;
layout(constant_id = 9) const uint DW_ = 1u;
layout(constant_id = 10) const uint SG = 1u;  // subgroups per workgroup, side by side along x
layout(constant_id = 11) const uint IR = 10u; // input rows of the tile: (R - 1) * SH + (KH - 1) * DH + 1
// Add to the output instead of overwriting it (as in conv2d_direct: a specialization constant,
// so that only the accumulating pipelines pay for the read in the epilogue).
layout(constant_id = 12) const uint ACCUMULATE = 0u;
const uint KK = KH_ * KW_;

layout(binding = 0) uniform samplerBuffer src_t;  // x [N,C,H,W]
layout(binding = 1) uniform samplerBuffer w_t;    // w [OC,C,KH,KW]
layout(std430, binding = 2) readonly buffer Bias { float bias[]; };
layout(std430, binding = 3) buffer Out { float dst[]; };  // y [N,OC,OH,OW]
layout(binding = 4) uniform samplerBuffer dst_t;  // binding 3's tensor: the accumulating reads

// The output row of the tile that input row ir reaches through tap row ky, or -1.
int out_row(uint ir, uint ky) {
  const int t = int(ir) - int(ky * DH_);
  return t >= 0 && t % int(SH_) == 0 && t / int(SH_) < int(R) ? t / int(SH_) : -1;
}
bool row_used(uint ir) {
  bool used = false;
  [[unroll]] for (uint ky = 0u; ky < KH_; ++ky) used = used || out_row(ir, ky) >= 0;
  return used;
}

void main() {
  const uint lane = gl_SubgroupInvocationID;
  const uint n = pc.n0 + gl_WorkGroupID.z;
  const uint ox0 = (gl_WorkGroupID.x * SG + gl_SubgroupID) * 8u * PJ + lane;
  const uint oy0 = gl_WorkGroupID.y * R;
  const int iy0 = int(oy0 * SH_) - pc.PH;
  int ix0[PJ];
  [[unroll]] for (uint j = 0u; j < PJ; ++j) ix0[j] = int((ox0 + 8u * j) * SW_) - pc.PW;

  float acc[OCN * R * PJ];
  [[unroll]] for (uint i = 0u; i < OCN * R * PJ; ++i) acc[i] = 0.0;
  const uint in_hw = pc.H * pc.W;
  for (uint c = 0u; c < pc.C; ++c) {
    float wv[OCN * KK];
    [[unroll]] for (uint o = 0u; o < OCN; ++o)
      [[unroll]] for (uint t = 0u; t < KK; ++t) wv[o * KK + t] = texelFetch(w_t, int((o * pc.C + c) * KK + t)).x;
    const uint cbase = (n * pc.C + c) * in_hw;
    [[unroll]] for (uint ir = 0u; ir < IR; ++ir) {
      if (!row_used(ir)) continue;
      const int iy = iy0 + int(ir);
      const bool row_ok = iy >= 0 && iy < int(pc.H);
      [[unroll]] for (uint kx = 0u; kx < KW_; ++kx) {
        float v[PJ];
        [[unroll]] for (uint j = 0u; j < PJ; ++j) {
          const int ix = ix0[j] + int(kx * DW_);
          const bool ok = row_ok && ix >= 0 && ix < int(pc.W);
          const float x = texelFetch(src_t, ok ? int(cbase + uint(iy) * pc.W + uint(ix)) : 0).x;
          v[j] = ok ? x : 0.0;
        }
        [[unroll]] for (uint ky = 0u; ky < KH_; ++ky) {
          const int r = out_row(ir, ky);
          if (r < 0) continue;
          [[unroll]] for (uint o = 0u; o < OCN; ++o)
            [[unroll]] for (uint j = 0u; j < PJ; ++j)
              acc[(o * R + uint(r)) * PJ + j] += wv[o * KK + ky * KW_ + kx] * v[j];
        }
      }
    }
  }

  [[unroll]] for (uint o = 0u; o < OCN; ++o) {
    const float b = (pc.flags & CONV_HAS_BIAS) != 0u ? bias[o] : 0.0;
    [[unroll]] for (uint r = 0u; r < R; ++r) {
      const uint oy = oy0 + r;
      if (oy >= pc.OH) continue;
      const uint base = ((n * pc.OC + o) * pc.OH + oy) * pc.OW;
      [[unroll]] for (uint j = 0u; j < PJ; ++j) {
        const uint ox = ox0 + 8u * j;
        if (ox >= pc.OW) continue;
        float v = acc[(o * R + r) * PJ + j] + b;
        if (ACCUMULATE != 0u) v += texelFetch(dst_t, int(base + ox)).x;
        dst[base + ox] = conv_activate(v);
      }
    }
  }
}
