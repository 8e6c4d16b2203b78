#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
#extension GL_EXT_control_flow_attributes : require
// Gradients of hmp::depth_normal_smoothness, gathers with g the upstream map, s = sign(e):
//   WRT 0 depth:   dD(q) = sum_j g(q) kappa(q,j) s_qj (-rho_qj) + sum_{i in N4(q)} g(i) kappa(i,q) s_iq
//   WRT 1 normals: dn(q) = sum_j g(q) kappa(q,j) s_qj (-D(q)) (r(q) - rho_qj r(j)) / (n_q . r(j))
//   WRT 2 kappa:   dkappa(p, p+o) = g(p) |e_{p,p+o}| + g(p+o) |e_{p+o,p}|   (o = x, y; 0 where no pair)
#include "loss_common.glsl"
layout(local_size_x = LOSS_LX, local_size_y = LOSS_LY) in;
layout(constant_id = 0) const uint WRT = 0;
EPC_INPUT(0, dep)
EPC_INPUT(1, nrm)
layout(std430, binding = 2) readonly buffer KI { vec4 kin[]; };
EPC_INPUT(3, kap)
EPC_INPUT(4, gloss)
layout(std430, binding = 5) buffer DX { float dx[]; };
layout(push_constant) uniform P { uint N, H, W; uint accumulate; } p;
#include "loss_depth_normal.glsl"

void put(uint i, float v) { dx[i] = p.accumulate != 0u ? dx[i] + v : v; }

void main() {
  uint n;
  int y, x;
  if (!grid_pixel(p.H, p.W, n, y, x)) return;
  const uint HW = p.H * p.W, hw = uint(y) * p.W + uint(x), idx = n * HW + hw;
  const ivec2 q = ivec2(x, y);
  const vec4 k = kin[n];
  const float Dq = READ(dep, idx), gq = READ(gloss, idx);
  const vec3 nq = normal_at(n, q);
  if (WRT == 2u) {
    // Pairs (q, q + x) and (q, q + y): channel 0 and 1 of kappa at q.
    [[unroll]] for (int c = 0; c < 2; ++c) {
      int dir = c == 0 ? 0 : 2;
      ivec2 j = q + N4_OFF[dir];
      float v = 0.0;
      if (inside(j)) {
        float e, rho, den, Dj = READ(dep, pix(n, j));
        if (asap_term(k, nq, q, j, Dq, Dj, e, rho, den)) v += gq * abs(e);
        if (asap_term(k, normal_at(n, j), j, q, Dj, Dq, e, rho, den)) v += READ(gloss, pix(n, j)) * abs(e);
      }
      put((2u * n + uint(c)) * HW + hw, v);
    }
    return;
  }
  if (WRT == 1u) {
    vec3 dn = vec3(0.0);
    [[unroll]] for (int dir = 0; dir < 4; ++dir) {
      ivec2 j = q + N4_OFF[dir];
      if (!inside(j)) continue;
      float e, rho, den;
      if (!asap_term(k, nq, q, j, Dq, READ(dep, pix(n, j)), e, rho, den)) continue;
      float c = gq * READ(kap, kappa_index(n, q, dir)) * sign0(e) * (-Dq) / den;
      dn += c * (pixel_ray(k, q.x, q.y) - rho * pixel_ray(k, j.x, j.y));
    }
    put((n * 3u) * HW + hw, dn.x);
    put((n * 3u + 1u) * HW + hw, dn.y);
    put((n * 3u + 2u) * HW + hw, dn.z);
    return;
  }
  float dd = 0.0;
  [[unroll]] for (int dir = 0; dir < 4; ++dir) {
    ivec2 j = q + N4_OFF[dir];
    if (!inside(j)) continue;
    float e, rho, den;
    const float Dj = READ(dep, pix(n, j));
    // q as the plane's pixel i of the pair (q, j).
    if (asap_term(k, nq, q, j, Dq, Dj, e, rho, den)) dd -= gq * READ(kap, kappa_index(n, q, dir)) * sign0(e) * rho;
    // q as the neighbour of the pair (j, q): the pair's direction seen from j is the opposite.
    int back = dir ^ 1;
    if (asap_term(k, normal_at(n, j), j, q, Dj, Dq, e, rho, den))
      dd += READ(gloss, pix(n, j)) * READ(kap, kappa_index(n, j, back)) * sign0(e);
  }
  put(idx, dd);
}
