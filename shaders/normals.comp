#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
#extension GL_EXT_control_flow_attributes : require
// Forward of hmp::normals_from_depth (formula in common/loss_normals.glsl), one pixel per
// invocation: normals [N,3,H,W] and the inverse length 1 / max(|v|, 1e-15) [N,1,H,W] that
// normals_bwd.comp needs.
#include "loss_common.glsl"
#include "loss_normals.glsl"
layout(local_size_x = LOSS_LX, local_size_y = LOSS_LY) in;
EPC_INPUT(0, dep)
layout(std430, binding = 1) readonly buffer KI { vec4 kin[]; };
layout(std430, binding = 2) writeonly buffer NO { float nrm[]; };
layout(std430, binding = 3) writeonly buffer IL { float invlen[]; };
layout(push_constant) uniform P { uint N, H, W; } p;

void main() {
  uint n;
  int y, x;
  if (!grid_pixel(p.H, p.W, n, y, x)) return;
  const uint HW = p.H * p.W, hw = uint(y) * p.W + uint(x), i = n * HW + hw;
  const vec4 k = kin[n];
  const vec3 X0 = READ(dep, i) * pixel_ray(k, x, y);
  vec3 a[8];
  bool in_[8];
  [[unroll]] for (int e = 0; e < 8; ++e) {
    ivec2 q = ivec2(x, y) + NB_OFF[e];
    in_[e] = q.x >= 0 && q.y >= 0 && q.x < int(p.W) && q.y < int(p.H);
    a[e] = in_[e] ? READ(dep, n * HW + uint(q.y) * p.W + uint(q.x)) * pixel_ray(k, q.x, q.y) - X0 : vec3(0.0);
  }
  vec3 v = vec3(0.0);
  [[unroll]] for (int e = 0; e < 8; ++e)
    if (in_[e] && in_[(e + 1) & 7]) v += cross(a[(e + 1) & 7], a[e]);
  float il = inversesqrt(max(dot(v, v), NORMAL_EPS2));
  vec3 nv = v * il;
  nrm[(n * 3u) * HW + hw] = nv.x;
  nrm[(n * 3u + 1u) * HW + hw] = nv.y;
  nrm[(n * 3u + 2u) * HW + hw] = nv.z;
  invlen[i] = il;
}
