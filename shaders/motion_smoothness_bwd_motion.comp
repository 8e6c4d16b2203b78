#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
#extension GL_EXT_control_flow_attributes : require
// Gradient of hmp::motion_smoothness / normal_smoothness for the field (WRT 0, [N,Cm,H,W])
// or the mask (WRT 1, [N,1,H,W]), as a gather. With g the upstream map and Md = S M:
//   dL/dMd_c(q) = MAG * 2 g(q) Md_c(q) + sum_{n in N4(q)} (g(q) + g(n)) kappa(q, n) sign(Md_c(q) - Md_c(n))
//   dM_c(q) = S(q) dL/dMd_c(q)  (= dL/dMd_c without a mask),   dS(q) = sum_c M_c(q) dL/dMd_c(q).
#include "loss_common.glsl"
layout(local_size_x = LOSS_LX, local_size_y = LOSS_LY) in;
layout(constant_id = 0) const bool MASKED = true;
layout(constant_id = 1) const bool MAG = true;
layout(constant_id = 2) const bool VEC = false;
layout(constant_id = 3) const uint WRT = 0;
EPC_INPUT(0, mot)
EPC_INPUT(1, kap)
EPC_INPUT(2, msk)
EPC_INPUT(3, gloss)
layout(std430, binding = 4) buffer DX { float dx[]; };
layout(std430, binding = 4) buffer DX4 { vec4 dx4[]; };
layout(push_constant) uniform P { uint N, Cm, H, W; uint accumulate; } p;
#include "loss_motion.glsl"

void main() {
  PixelRun r;
  if (!pixel_run(p.H, p.W, r)) return;
  const uint HW = p.H * p.W;
  const int W = int(p.W), H = int(p.H);
  const uint kbase = 2u * r.plane * HW, gbase = r.plane * HW;
  float kr[6], kd[4], ku[4], gv[6], gu[4], gd[4];
  LOAD6_ZERO(kap, kap4, VEC, kbase + uint(r.y) * p.W, r.x0, p.W, kr);
  LOAD4(kap, kap4, VEC, kbase + HW + uint(r.y) * p.W, r.x0, p.W, kd);
  LOAD6_ZERO(gloss, gl4, VEC, gbase + uint(r.y) * p.W, r.x0, p.W, gv);
  if (r.y >= 1) {
    LOAD4(kap, kap4, VEC, kbase + HW + uint(r.y - 1) * p.W, r.x0, p.W, ku);
    LOAD4(gloss, gl4, VEC, gbase + uint(r.y - 1) * p.W, r.x0, p.W, gu);
  } else {
    ku = float[4](0.0, 0.0, 0.0, 0.0);
    gu = ku;
  }
  if (r.y + 1 < H) LOAD4(gloss, gl4, VEC, gbase + uint(r.y + 1) * p.W, r.x0, p.W, gd)
  else gd = float[4](0.0, 0.0, 0.0, 0.0);
  // Pair weights (g(q) + g(n)) * kappa(q, n) for the four neighbours.
  float wr[4], wl[4], wd[4], wu[4];
  [[unroll]] for (int k = 0; k < 4; ++k) {
    int xx = r.x0 + k;
    wr[k] = xx + 1 < W ? (gv[k + 1] + gv[k + 2]) * kr[k + 1] : 0.0;
    wl[k] = xx >= 1 ? (gv[k + 1] + gv[k]) * kr[k] : 0.0;
    wd[k] = r.y + 1 < H ? (gv[k + 1] + gd[k]) * kd[k] : 0.0;
    wu[k] = r.y >= 1 ? (gv[k + 1] + gu[k]) * ku[k] : 0.0;
  }
  float sv[4];
  if (MASKED) LOAD4(msk, msk4, VEC, r.plane * HW + uint(r.y) * p.W, r.x0, p.W, sv)
  else sv = float[4](1.0, 1.0, 1.0, 1.0);
  float ds[4] = float[4](0.0, 0.0, 0.0, 0.0);
  for (uint c = 0u; c < p.Cm; ++c) {
    float v[6], up[4], dn[4], dmd[4];
    md_row6(r.plane, c, r.y, r.x0, v);
    md_row4(r.plane, c, r.y - 1, r.x0, up);
    md_row4(r.plane, c, r.y + 1, r.x0, dn);
    [[unroll]] for (int k = 0; k < 4; ++k) {
      float m = v[k + 1];
      dmd[k] = (MAG ? 2.0 * gv[k + 1] * m : 0.0) + wr[k] * sign0(m - v[k + 2]) + wl[k] * sign0(m - v[k]) +
               wd[k] * sign0(m - dn[k]) + wu[k] * sign0(m - up[k]);
    }
    const uint base = (r.plane * p.Cm + c) * HW + uint(r.y) * p.W;
    if (WRT == 0u) {
      [[unroll]] for (int k = 0; k < 4; ++k) dmd[k] *= sv[k];
      STORE4(dx, dx4, VEC, base, r.x0, p.W, dmd, p.accumulate != 0u);
    } else {
      float mv[4];
      LOAD4(mot, mot4, VEC, base, r.x0, p.W, mv);
      [[unroll]] for (int k = 0; k < 4; ++k) ds[k] += mv[k] * dmd[k];
    }
  }
  if (WRT == 1u) STORE4(dx, dx4, VEC, r.plane * HW + uint(r.y) * p.W, r.x0, p.W, ds, p.accumulate != 0u);
}
