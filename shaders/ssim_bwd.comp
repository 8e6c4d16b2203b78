#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
#extension GL_EXT_control_flow_attributes : require
// Gradient of hmp::ssim_loss_map (MODE 0) / hmp::photometric_map (MODE 1) for one input
// (WRT 0: x / target, 1: y / synth), as a gather (no atomics): with g(p) the upstream
// gradient times `scale` and sens from ssim.comp,
//   dx(q) = 1/9 sum_p cnt(p, q) g(p) [dl/dmu_x(p) + 2 x(q) dl/dE[xx](p) + y(q) dl/dE[xy](p)]
// over the 3x3 pixels p around q, cnt(p, q) the number of p's reflect-padded window taps that
// read q (common/loss_common.glsl reflect_count; separable: cnt_y * cnt_x). MODE 1 adds the
// L1 term l1 * g(q) * sign(own - other). Blocks of SSIM_ROWS x LOSS_RUN outputs per
// invocation: each of the SSIM_ROWS + 2 rows of g and sens is loaded once.
#include "loss_common.glsl"
#include "loss_ssim.glsl"
layout(local_size_x = LOSS_LX, local_size_y = LOSS_LY) in;
layout(constant_id = 0) const uint WRT = 0;
layout(constant_id = 1) const uint MODE = 0;
layout(constant_id = 2) const bool VEC = false;
EPC_INPUT(0, x)
EPC_INPUT(1, y)
EPC_INPUT(2, sens)
EPC_INPUT(3, gy)
layout(std430, binding = 4) buffer DX { float dx[]; };
layout(std430, binding = 4) buffer DX4 { vec4 dx4[]; };
layout(push_constant) uniform P { uint N, C, H, W; float scale; float l1; uint accumulate; } p;

void main() {
  PixelRun r;
  if (!pixel_block(p.H, p.W, SSIM_ROWS, r)) return;
  const uint HW = p.H * p.W, total = p.N * p.C * HW;
  const uint gplane = MODE == 0u ? r.plane : r.plane / p.C;
  const uint own_sens = WRT == 0u ? 0u : total;
  const int H = int(p.H);
  // Horizontal tap counts cnt(px, qx) for px = qx - 1 + j: the same on every row.
  float cx[4][3];
  [[unroll]] for (int k = 0; k < 4; ++k)
    [[unroll]] for (int j = 0; j < 3; ++j) cx[k][j] = reflect_count(r.x0 + k - 1 + j, r.x0 + k, int(p.W));
  float sm[SSIM_ROWS][4], sd[SSIM_ROWS][4], sx[SSIM_ROWS][4];
  [[unroll]] for (int t = 0; t < SSIM_ROWS; ++t) {
    sm[t] = float[4](0.0, 0.0, 0.0, 0.0);
    sd[t] = sm[t];
    sx[t] = sm[t];
  }
  // Input rows py = y0 - 1 .. y0 + SSIM_ROWS (those inside the image).
  [[unroll]] for (int t = 0; t < SSIM_ROWS + 2; ++t) {
    // Rows outside the image are clamped in and weighted 0 (reflect_count): no run-time exit,
    // so that the loop unrolls and the arrays stay in registers.
    const int py = r.y - 1 + t, pyc = clamp(py, 0, H - 1);
    const uint gbase = gplane * HW + uint(pyc) * p.W, sbase = r.plane * HW + uint(pyc) * p.W;
    float gv[6], hm[6], hd[6], hx[6];
    LOAD6_ZERO(gy, gy4, VEC, gbase, r.x0, p.W, gv);
    LOAD6_ZERO(sens, sens4, VEC, own_sens + sbase, r.x0, p.W, hm);
    LOAD6_ZERO(sens, sens4, VEC, 2u * total + sbase, r.x0, p.W, hd);
    LOAD6_ZERO(sens, sens4, VEC, 3u * total + sbase, r.x0, p.W, hx);
    float am[4], ad[4], ax[4];  // horizontal gathers of this row
    [[unroll]] for (int k = 0; k < 4; ++k) {
      am[k] = 0.0;
      ad[k] = 0.0;
      ax[k] = 0.0;
      [[unroll]] for (int j = 0; j < 3; ++j) {
        float w = cx[k][j] * gv[k + j];
        am[k] += w * hm[k + j];
        ad[k] += w * hd[k + j];
        ax[k] += w * hx[k + j];
      }
    }
    // Row py reaches output rows py - 1, py, py + 1 of the block.
    [[unroll]] for (int out_row = 0; out_row < SSIM_ROWS; ++out_row) {
      if (t - out_row >= 0 && t - out_row <= 2) {
        const float wy = reflect_count(py, r.y + out_row, H);
        [[unroll]] for (int k = 0; k < 4; ++k) {
          sm[out_row][k] += wy * am[k];
          sd[out_row][k] += wy * ad[k];
          sx[out_row][k] += wy * ax[k];
        }
      }
    }
  }
  const float f = p.scale / 9.0;
  [[unroll]] for (int t = 0; t < SSIM_ROWS; ++t) {
    const int qy = min(r.y + t, H - 1);  // rows past the image: computed, not stored
    const uint base = r.plane * HW + uint(qy) * p.W;
    float xv[4], yv[4], gq[4], d[4];
    LOAD4(x, x4, VEC, base, r.x0, p.W, xv);
    LOAD4(y, y4, VEC, base, r.x0, p.W, yv);
    if (MODE == 1u) LOAD4(gy, gy4, VEC, gplane * HW + uint(qy) * p.W, r.x0, p.W, gq);
    [[unroll]] for (int k = 0; k < 4; ++k) {
      float own = WRT == 0u ? xv[k] : yv[k], other = WRT == 0u ? yv[k] : xv[k];
      d[k] = f * (sm[t][k] + 2.0 * own * sd[t][k] + other * sx[t][k]);
      if (MODE == 1u) d[k] += p.l1 * gq[k] * sign0(own - other);
    }
    if (r.y + t < H) STORE4(dx, dx4, VEC, base, r.x0, p.W, d, p.accumulate != 0u);
  }
}
