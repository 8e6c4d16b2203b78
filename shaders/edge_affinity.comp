#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
#extension GL_EXT_control_flow_attributes : require
// hmp::edge_affinity: for E [N,1,H,W], kappa [N,2,H,W] with channel 0 the pair (p, p + x)
// and channel 1 the pair (p, p + y):
//   MODE 0 (EPC eq. 3 / LEGO): kappa = exp(-alpha * max(E(p), E(p_n)))
//   MODE 1 (gate):             kappa = 1 - max(E(p), E(p_n))
// and 0 where the neighbour is outside the image (last column of channel 0, last row of 1).
#include "loss_common.glsl"
layout(local_size_x = LOSS_LX, local_size_y = LOSS_LY) in;
layout(constant_id = 0) const uint MODE = 0;
layout(constant_id = 1) const bool VEC = false;
EPC_INPUT(0, e)
layout(std430, binding = 1) buffer K { float kap[]; };
layout(std430, binding = 1) buffer K4 { vec4 kap4[]; };
layout(push_constant) uniform P { uint N, H, W; float alpha; } p;

float affinity(float m) { return MODE == 0u ? exp(-p.alpha * m) : 1.0 - m; }

void main() {
  PixelRun r;
  if (!pixel_run(p.H, p.W, r)) return;
  const uint HW = p.H * p.W;
  const uint row = r.plane * HW + uint(r.y) * p.W;
  const bool down = r.y + 1 < int(p.H);
  float ev[6], en[4], kr[4], kd[4];
  LOAD6_ZERO(e, e4, VEC, row, r.x0, p.W, ev);
  LOAD4(e, e4, VEC, down ? row + p.W : row, r.x0, p.W, en);
  [[unroll]] for (int k = 0; k < 4; ++k) {
    kr[k] = r.x0 + k + 1 < int(p.W) ? affinity(max(ev[k + 1], ev[k + 2])) : 0.0;
    kd[k] = down ? affinity(max(ev[k + 1], en[k])) : 0.0;
  }
  const uint out_row = 2u * r.plane * HW + uint(r.y) * p.W;
  STORE4(kap, kap4, VEC, out_row, r.x0, p.W, kr, false);
  STORE4(kap, kap4, VEC, out_row + HW, r.x0, p.W, kd, false);
}
