#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
#extension GL_EXT_control_flow_attributes : require
// Forward of hmp::depth_normal_smoothness (common/loss_depth_normal.glsl): L [N,1,H,W], one
// pixel per invocation.
#include "loss_common.glsl"
layout(local_size_x = LOSS_LX, local_size_y = LOSS_LY) in;
EPC_INPUT(0, dep)
EPC_INPUT(1, nrm)
layout(std430, binding = 2) readonly buffer KI { vec4 kin[]; };
EPC_INPUT(3, kap)
layout(std430, binding = 4) writeonly buffer O { float o[]; };
layout(push_constant) uniform P { uint N, H, W; } p;
#include "loss_depth_normal.glsl"

void main() {
  uint n;
  int y, x;
  if (!grid_pixel(p.H, p.W, n, y, x)) return;
  const uint HW = p.H * p.W, hw = uint(y) * p.W + uint(x), idx = n * HW + hw;
  const ivec2 i = ivec2(x, y);
  const vec4 k = kin[n];
  const vec3 ni = normal_at(n, i);
  const float Di = READ(dep, idx);
  float l = 0.0;
  [[unroll]] for (int dir = 0; dir < 4; ++dir) {
    ivec2 j = i + N4_OFF[dir];
    if (!inside(j)) continue;
    float e, rho, den;
    if (asap_term(k, ni, i, j, Di, READ(dep, pix(n, j)), e, rho, den)) l += READ(kap, kappa_index(n, i, dir)) * abs(e);
  }
  o[idx] = l;
}
