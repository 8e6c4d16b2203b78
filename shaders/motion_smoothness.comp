#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
#extension GL_EXT_control_flow_attributes : require
// Forward of hmp::motion_smoothness (MASKED, MAG) and hmp::normal_smoothness (neither): the
// per-pixel map L(p) of common/loss_motion.glsl, [N,1,H,W].
#include "loss_common.glsl"
layout(local_size_x = LOSS_LX, local_size_y = LOSS_LY) in;
layout(constant_id = 0) const bool MASKED = true;
layout(constant_id = 1) const bool MAG = true;
layout(constant_id = 2) const bool VEC = false;
EPC_INPUT(0, mot)
EPC_INPUT(1, kap)
EPC_INPUT(2, msk)
layout(std430, binding = 3) buffer O { float o[]; };
layout(std430, binding = 3) buffer O4 { vec4 o4[]; };
layout(push_constant) uniform P { uint N, Cm, H, W; } p;
#include "loss_motion.glsl"

void main() {
  PixelRun r;
  if (!pixel_run(p.H, p.W, r)) return;
  const uint HW = p.H * p.W;
  const int W = int(p.W), H = int(p.H);
  const uint kbase = 2u * r.plane * HW;
  // kr at x0-1 .. x0+4 (pairs to the right), kd on rows y-1 and y (pairs downwards).
  float kr[6], kd[4], ku[4];
  LOAD6_ZERO(kap, kap4, VEC, kbase + uint(r.y) * p.W, r.x0, p.W, kr);
  LOAD4(kap, kap4, VEC, kbase + HW + uint(r.y) * p.W, r.x0, p.W, kd);
  if (r.y >= 1) LOAD4(kap, kap4, VEC, kbase + HW + uint(r.y - 1) * p.W, r.x0, p.W, ku)
  else ku = float[4](0.0, 0.0, 0.0, 0.0);
  [[unroll]] for (int k = 0; k < 4; ++k) {
    int xx = r.x0 + k;
    if (xx + 1 >= W) kr[k + 1] = 0.0;  // pair (p, p + x) exists only for x < W - 1
    if (xx < 1) kr[k] = 0.0;
    if (r.y + 1 >= H) kd[k] = 0.0;
  }
  float l[4] = float[4](0.0, 0.0, 0.0, 0.0);
  for (uint c = 0u; c < p.Cm; ++c) {
    float v[6], up[4], dn[4];
    md_row6(r.plane, c, r.y, r.x0, v);
    md_row4(r.plane, c, r.y - 1, r.x0, up);
    md_row4(r.plane, c, r.y + 1, r.x0, dn);
    [[unroll]] for (int k = 0; k < 4; ++k) {
      float m = v[k + 1];
      if (MAG) l[k] += m * m;
      l[k] += kr[k + 1] * abs(m - v[k + 2]) + kr[k] * abs(m - v[k]) + kd[k] * abs(m - dn[k]) + ku[k] * abs(m - up[k]);
    }
  }
  STORE4(o, o4, VEC, r.plane * HW + uint(r.y) * p.W, r.x0, p.W, l, false);
}
