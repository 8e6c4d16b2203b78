#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
#extension GL_EXT_control_flow_attributes : require
// Gradient of hmp::motion_smoothness / normal_smoothness for kappa [N,2,H,W]: each pair
// (p, n) enters L(p) and L(n), so
//   dkappa[n, 0, p] = (g(p) + g(p + x)) |Md(p) - Md(p + x)|_1   (x < W - 1, else 0)
//   dkappa[n, 1, p] = (g(p) + g(p + y)) |Md(p) - Md(p + y)|_1   (y < H - 1, else 0).
#include "loss_common.glsl"
layout(local_size_x = LOSS_LX, local_size_y = LOSS_LY) in;
layout(constant_id = 0) const bool MASKED = true;
layout(constant_id = 1) const bool MAG = true;
layout(constant_id = 2) const bool VEC = false;
EPC_INPUT(0, mot)
EPC_INPUT(1, msk)
EPC_INPUT(2, gloss)
layout(std430, binding = 3) buffer DK { float dk[]; };
layout(std430, binding = 3) buffer DK4 { vec4 dk4[]; };
layout(push_constant) uniform P { uint N, Cm, H, W; uint accumulate; } p;
#include "loss_motion.glsl"

void main() {
  PixelRun r;
  if (!pixel_run(p.H, p.W, r)) return;
  const uint HW = p.H * p.W;
  const int W = int(p.W), H = int(p.H);
  const bool down = r.y + 1 < H;
  float gv[6], gd[4];
  LOAD6_ZERO(gloss, gl4, VEC, r.plane * HW + uint(r.y) * p.W, r.x0, p.W, gv);
  if (down) LOAD4(gloss, gl4, VEC, r.plane * HW + uint(r.y + 1) * p.W, r.x0, p.W, gd)
  else gd = float[4](0.0, 0.0, 0.0, 0.0);
  float ar[4] = float[4](0.0, 0.0, 0.0, 0.0), ad[4] = ar;
  for (uint c = 0u; c < p.Cm; ++c) {
    float v[6], dn[4];
    md_row6(r.plane, c, r.y, r.x0, v);
    md_row4(r.plane, c, r.y + 1, r.x0, dn);
    [[unroll]] for (int k = 0; k < 4; ++k) {
      ar[k] += abs(v[k + 1] - v[k + 2]);
      ad[k] += abs(v[k + 1] - dn[k]);
    }
  }
  float kr[4], kd[4];
  [[unroll]] for (int k = 0; k < 4; ++k) {
    kr[k] = r.x0 + k + 1 < W ? (gv[k + 1] + gv[k + 2]) * ar[k] : 0.0;
    kd[k] = down ? (gv[k + 1] + gd[k]) * ad[k] : 0.0;
  }
  const uint base = 2u * r.plane * HW + uint(r.y) * p.W;
  STORE4(dk, dk4, VEC, base, r.x0, p.W, kr, p.accumulate != 0u);
  STORE4(dk, dk4, VEC, base + HW, r.x0, p.W, kd, p.accumulate != 0u);
}
