#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
#extension GL_EXT_control_flow_attributes : require
// Forward of hmp::smoothness (formula in common/loss_smoothness.glsl): each invocation sums
// t_x / count_x + t_y / count_y over its run of LOSS_RUN pixels into partial[invocation];
// the op then reduces the partials with the engine's deterministic ops::sum.
#include "loss_smoothness.glsl"
layout(local_size_x = LOSS_LX, local_size_y = LOSS_LY) in;
layout(constant_id = 0) const uint ORDER = 1;
layout(constant_id = 1) const bool VEC = false;
EPC_INPUT(0, d)
EPC_INPUT(1, img)
layout(std430, binding = 2) writeonly buffer Part { float part[]; };
layout(push_constant) uniform P { uint N, K, C, H, W; float inv_nx, inv_ny; uint runs; } p;

void main() {
  PixelRun r;
  if (!pixel_run(p.H, p.W, r)) return;
  const uint inv = (r.plane * p.H + uint(r.y)) * p.runs + uint(r.x0) / uint(LOSS_RUN);
  const uint HW = p.H * p.W;
  const uint n = r.plane / p.K;
  const int W = int(p.W), H = int(p.H);
  const int yu = max(r.y - 1, 0), yd = min(r.y + 1, H - 1);
  // Image gradients, summed over channels.
  float gx[4] = float[4](0.0, 0.0, 0.0, 0.0), gy[4] = gx;
  for (uint c = 0u; c < p.C; ++c) {
    uint pb = (n * p.C + c) * HW;
    float iv[6], idn[4];
    LOAD6_ZERO(img, img4, VEC, pb + uint(r.y) * p.W, r.x0, p.W, iv);
    LOAD4(img, img4, VEC, pb + uint(yd) * p.W, r.x0, p.W, idn);
    if (ORDER == 1u) {
      [[unroll]] for (int k = 0; k < 4; ++k) {
        gx[k] += abs(iv[k + 2] - iv[k + 1]);
        gy[k] += abs(idn[k] - iv[k + 1]);
      }
    } else {
      float iup[4];
      LOAD4(img, img4, VEC, pb + uint(yu) * p.W, r.x0, p.W, iup);
      [[unroll]] for (int k = 0; k < 4; ++k) {
        gx[k] += abs(iv[k + 2] - iv[k]);
        gy[k] += abs(idn[k] - iup[k]);
      }
    }
  }
  const float wscale = ORDER == 1u ? -1.0 / float(p.C) : -0.5 / float(p.C);
  const uint db = r.plane * HW;
  float dv[6], ddn[4];
  LOAD6_ZERO(d, d4, VEC, db + uint(r.y) * p.W, r.x0, p.W, dv);
  LOAD4(d, d4, VEC, db + uint(yd) * p.W, r.x0, p.W, ddn);
  float sx = 0.0, sy = 0.0;
  if (ORDER == 1u) {
    [[unroll]] for (int k = 0; k < 4; ++k) {
      int xx = r.x0 + k;
      if (xx + 1 < W) sx += abs(dv[k + 2] - dv[k + 1]) * exp(wscale * gx[k]);
      if (xx < W && r.y + 1 < H) sy += abs(ddn[k] - dv[k + 1]) * exp(wscale * gy[k]);
    }
  } else {
    float dup[4];
    LOAD4(d, d4, VEC, db + uint(yu) * p.W, r.x0, p.W, dup);
    [[unroll]] for (int k = 0; k < 4; ++k) {
      int xx = r.x0 + k;
      if (xx >= 1 && xx + 1 < W) sx += abs(dv[k] - 2.0 * dv[k + 1] + dv[k + 2]) * exp(wscale * gx[k]);
      if (xx < W && r.y >= 1 && r.y + 1 < H) sy += abs(dup[k] - 2.0 * dv[k + 1] + ddn[k]) * exp(wscale * gy[k]);
    }
  }
  part[inv] = sx * p.inv_nx + sy * p.inv_ny;
}
