#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
#extension GL_EXT_control_flow_attributes : require
// Gradient of hmp::edge_affinity for E, as a gather over the (up to) four pairs that contain
// q. The max passes the gradient to one end of each pair: to p (the left / upper pixel) when
// E(p) >= E(p_n), else to p_n. d kappa / d max = -alpha * kappa (MODE 0) or -1 (MODE 1).
#include "loss_common.glsl"
layout(local_size_x = LOSS_LX, local_size_y = LOSS_LY) in;
layout(constant_id = 0) const uint MODE = 0;
EPC_INPUT(0, e)
EPC_INPUT(1, kap)
EPC_INPUT(2, dk)
layout(std430, binding = 3) buffer DE { float de[]; };
layout(push_constant) uniform P { uint N, H, W; float alpha; uint accumulate; } p;

uint HW;
// Gradient through pair index i (into kappa / dkappa) when the max was taken at the pixel.
float pair_grad(uint i) { return MODE == 0u ? -p.alpha * READ(kap, i) * READ(dk, i) : -READ(dk, i); }

void main() {
  PixelRun r;
  if (!pixel_run(p.H, p.W, r)) return;
  HW = p.H * p.W;
  const int W = int(p.W), H = int(p.H);
  const uint row = r.plane * HW + uint(r.y) * p.W;
  const uint krow = 2u * r.plane * HW + uint(r.y) * p.W;  // channel 0 of kappa at row y
  [[unroll]] for (int k = 0; k < 4; ++k) {
    int xx = r.x0 + k;
    if (xx >= W) break;
    uint q = row + uint(xx);
    float eq = READ(e, q), g = 0.0;
    if (xx + 1 < W && eq >= READ(e, q + 1)) g += pair_grad(krow + uint(xx));
    if (xx >= 1 && eq > READ(e, q - 1)) g += pair_grad(krow + uint(xx - 1));
    if (r.y + 1 < H && eq >= READ(e, q + p.W)) g += pair_grad(krow + HW + uint(xx));
    if (r.y >= 1 && eq > READ(e, q - p.W)) g += pair_grad(krow + HW + uint(xx) - p.W);
    de[q] = p.accumulate != 0u ? de[q] + g : g;
  }
}
