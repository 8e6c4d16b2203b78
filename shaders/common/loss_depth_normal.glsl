// 3D-ASAP depth term of L_dne (LEGO, Yang et al. CVPR 2018, arXiv 1803.05648; normal-to-depth
// of Yang et al. AAAI 2018, arXiv 1711.03665): the plane through X(i) = D(i) r(i) with normal
// n(i) predicts the depth at neighbour j as
//   psi_i(j) = (n_i . X(i)) / (n_i . r(j)) = D(i) rho_ij,   rho_ij = (n_i . r(i)) / (n_i . r(j)),
// and the per-pixel map is L(i) = sum_{j in N4(i)} kappa(i, j) |D(j) - psi_i(j)|. A pair whose
// denominator |n_i . r(j)| < ASAP_DEN_EPS (the plane nearly contains the ray) is left out.
// The including shader declares dep (depth), nrm (normals [N,3,H,W], an EPC_INPUT), kin (vec4 intrinsics),
// kap (kappa [N,2,H,W]) and the push block p with N, H, W.
#ifndef LOSS_DEPTH_NORMAL_GLSL
#define LOSS_DEPTH_NORMAL_GLSL
#include "loss_normals.glsl"

#define ASAP_DEN_EPS 1.0e-4

const ivec2 N4_OFF[4] = ivec2[4](ivec2(1, 0), ivec2(-1, 0), ivec2(0, 1), ivec2(0, -1));

bool inside(ivec2 q) { return q.x >= 0 && q.y >= 0 && q.x < int(p.W) && q.y < int(p.H); }
uint pix(uint n, ivec2 q) { return n * p.H * p.W + uint(q.y) * p.W + uint(q.x); }
vec3 normal_at(uint n, ivec2 q) {
  const uint HW = p.H * p.W, j = uint(q.y) * p.W + uint(q.x);
  return vec3(READ(nrm, (n * 3u) * HW + j), READ(nrm, (n * 3u + 1u) * HW + j), READ(nrm, (n * 3u + 2u) * HW + j));
}
// Index into kappa of the pair (q, q + N4_OFF[dir]); the pair must exist.
uint kappa_index(uint n, ivec2 q, int dir) {
  const uint HW = p.H * p.W;
  ivec2 a = dir == 1 ? q - ivec2(1, 0) : (dir == 3 ? q - ivec2(0, 1) : q);  // the left / upper end
  return (2u * n + (dir >= 2 ? 1u : 0u)) * HW + uint(a.y) * p.W + uint(a.x);
}
// The term of the ordered pair (i, j = i + off): e = D(j) - D(i) rho; false when left out.
bool asap_term(vec4 k, vec3 ni, ivec2 i, ivec2 j, float Di, float Dj, out float e, out float rho, out float den) {
  vec3 ri = pixel_ray(k, i.x, i.y), rj = pixel_ray(k, j.x, j.y);
  den = dot(ni, rj);
  if (!(abs(den) >= ASAP_DEN_EPS)) { e = 0.0; rho = 0.0; return false; }
  rho = dot(ni, ri) / den;
  e = Dj - Di * rho;
  return true;
}

#endif
