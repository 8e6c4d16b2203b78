#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
#extension GL_EXT_control_flow_attributes : require
// Gradient of hmp::normals_from_depth for the depth, as a gather over the 3x3 pixels p whose
// normal uses D(q). With G(p) = (g(p) - n (n . g(p))) / |v(p)| the gradient reaching v(p) and
// val_k(p) = both neighbours of pair k inside:
//   dL/da_m(p)  = (val_{m-1} a_{m-1} - val_m a_{m+1}) x G(p)
//   dL/dX(p)    = -sum_m dL/da_m(p) = -(sum_k (val_k - val_{k-1}) a_k) x G(p)
//   dD(q)       = ray(q) . [dL/dX(q) + sum_{m : q = p + e_m} dL/da_m(p)]
// Everything lies in the 3x3 window of q (neighbouring ring offsets differ by one step).
#include "loss_common.glsl"
#include "loss_normals.glsl"
layout(local_size_x = LOSS_LX, local_size_y = LOSS_LY) in;
EPC_INPUT(0, dep)
layout(std430, binding = 1) readonly buffer KI { vec4 kin[]; };
EPC_INPUT(2, nrm)
EPC_INPUT(3, invlen)
EPC_INPUT(4, gn)
layout(std430, binding = 5) buffer DD { float dd[]; };
layout(push_constant) uniform P { uint N, H, W; uint accumulate; } p;

void main() {
  uint n;
  int y, x;
  if (!grid_pixel(p.H, p.W, n, y, x)) return;
  const uint HW = p.H * p.W, hw = uint(y) * p.W + uint(x), i = n * HW + hw;
  const vec4 k = kin[n];
  // Points and inside flags of the 3x3 window around q, and G at each window pixel.
  vec3 X[9], G[9];
  bool in_[9];
  [[unroll]] for (int c = 0; c < 9; ++c) {
    ivec2 o = ivec2(c % 3 - 1, c / 3 - 1);
    ivec2 q = ivec2(x, y) + o;
    in_[c] = q.x >= 0 && q.y >= 0 && q.x < int(p.W) && q.y < int(p.H);
    X[c] = vec3(0.0);
    G[c] = vec3(0.0);
    if (in_[c]) {
      uint j = n * HW + uint(q.y) * p.W + uint(q.x);
      X[c] = READ(dep, j) * pixel_ray(k, q.x, q.y);
      uint jj = uint(q.y) * p.W + uint(q.x);
      vec3 nv = vec3(READ(nrm, (n * 3u) * HW + jj), READ(nrm, (n * 3u + 1u) * HW + jj), READ(nrm, (n * 3u + 2u) * HW + jj));
      vec3 gv = vec3(READ(gn, (n * 3u) * HW + jj), READ(gn, (n * 3u + 1u) * HW + jj), READ(gn, (n * 3u + 2u) * HW + jj));
      G[c] = (gv - nv * dot(nv, gv)) * READ(invlen, j);
    }
  }
  // q as the centre of its own normal.
  vec3 s = vec3(0.0);
  bool val[8];
  [[unroll]] for (int e = 0; e < 8; ++e) val[e] = in_[win(NB_OFF[e])] && in_[win(NB_OFF[(e + 1) & 7])];
  [[unroll]] for (int e = 0; e < 8; ++e) {
    float w = (val[e] ? 1.0 : 0.0) - (val[(e + 7) & 7] ? 1.0 : 0.0);
    s += w * (X[win(NB_OFF[e])] - X[4]);
  }
  vec3 dX = -cross(s, G[4]);
  // q as neighbour e_m of p = q - e_m.
  [[unroll]] for (int m = 0; m < 8; ++m) {
    ivec2 po = -NB_OFF[m];
    if (!in_[win(po)]) continue;
    ivec2 om = po + NB_OFF[(m + 7) & 7], op = po + NB_OFF[(m + 1) & 7];
    vec3 Xp = X[win(po)];
    vec3 t = vec3(0.0);
    if (in_[win(om)]) t += X[win(om)] - Xp;  // val_{m-1}: e_{m-1} and e_m (= q) inside
    if (in_[win(op)]) t -= X[win(op)] - Xp;  // val_m
    dX += cross(t, G[win(po)]);
  }
  float v = dot(pixel_ray(k, x, y), dX);
  dd[i] = p.accumulate != 0u ? dd[i] + v : v;
}
