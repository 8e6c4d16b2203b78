#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Range map of Wang et al. 2018 (occlusion-aware flow), deterministic: every pixel p of view s
// splats weight 1 to p + F_s->t(p) in view t, split bilinearly over the 4 neighbouring pixel
// centres, with fixed-point integer atomics (integer addition is associative, so the sums are
// the same bits in any order).
//
// Fixed point: the target position's fractional parts are rounded to A/2^16, B/2^16 (A, B in
// [0, 2^16); a part that rounds up to 1 moves to the next pixel) and the tap weights are the
// integers  q11 = round(A B / 2^16),  q10 = A - q11,  q01 = B - q11,  q00 = 2^16 - A - B + q11:
// all >= 0 and summing to exactly 2^16, so every source pixel adds exactly 1.0 in total.
// Per tap |q / 2^16 - w| <= 3 * 2^-17 < 2^-15 (2^-17 from each rounded fraction, 2^-17 from
// rounding q11; q10 = A(1-B) - (q11 - AB) etc.), so the range at a pixel reached by k taps is
// within k * 2^-15 of the exact bilinear splat.
//
// acc (uint bits, zeroed before this pass): with WRAP, [N,2,H,W]: plane 0 the sum modulo 2^32,
// plane 1 non-zero when that sum wrapped (sum >= 2^32, i.e. range >= 65536: whether any add
// wraps depends only on the total, not the order, so this stays deterministic). Without WRAP
// (planes of H*W < 2^16 pixels: a sum is at most H*W*2^16 < 2^32, no wrap possible), [N,1,H,W].
// Non-finite flow, or a target with all four taps outside the image, adds nothing.
#include "geometry.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const uint GROUPS = 4;
layout(constant_id = 1) const bool WRAP = true;
layout(std430, binding = 0) readonly buffer F { float fl[]; };
layout(std430, binding = 0) readonly buffer F4 { vec4 fl4[]; };
layout(std430, binding = 1) buffer A { uint acc[]; };
layout(push_constant) uniform Push { uint n, w, h, hw, chunks; } p;

const uint NONE = 0xffffffffu;

// Plane index of pixel (x, y), NONE outside the image.
uint tap_index(int x, int y) {
  return (x < 0 || y < 0 || x >= int(p.w) || y >= int(p.h)) ? NONE : uint(y) * p.w + uint(x);
}

// acc[sums + idx] += q (nothing for q == 0 or idx == NONE), flagging a wrap.
void add_at(uint sums, uint idx, uint q) {
  if (q == 0u || idx == NONE) return;
  const uint a = sums + idx;
  if (WRAP) {
    const uint old = atomicAdd(acc[a], q);
    if (old + q < old) atomicOr(acc[a + p.hw], 1u);
  } else {
    atomicAdd(acc[a], q);
  }
}

// Rounds the fractional part of c (c >= -1) to 16 bits: c ~ cell + frac / 2^16.
void split(float c, out int cell, out uint frac) {
  const float f = floor(c);
  cell = int(f);
  frac = uint((c - f) * 65536.0 + 0.5);
  if (frac >= 65536u) {
    frac = 0u;
    cell += 1;
  }
}

void main() {
  uint b, first;
  if (!geo_chunk(flat_invocation(EPC_LOCAL), p.n, p.chunks, GROUPS, b, first)) return;
  const uint hw = p.hw;
  const bool fast = (hw & 3u) == 0u;
  const uint sums = b * (WRAP ? 2u : 1u) * hw;
  const float W = float(p.w), H = float(p.h);
  GeoWalk walk = geo_walk_begin(first, p.w);
  uint pend_i[2] = uint[2](NONE, NONE), pend_q[2] = uint[2](0u, 0u);
  [[unroll]] for (uint g = 0u; g < GROUPS; ++g) {
    const uint i = first + 4u * g;
    if (i >= hw) break;
    const uvec4 lane = geo_lanes(i, hw);
    vec4 u, v, x, y;
    GEO_LOAD(u, fl, b * 2u * hw)
    GEO_LOAD(v, fl, b * 2u * hw + hw)
    geo_walk_xy(walk, i, p.w, x, y);
    const vec4 tx = x + u, ty = y + v;
    [[unroll]] for (uint l = 0u; l < 4u; ++l) {
      // NaN fails every comparison; the range test also keeps int() conversions defined.
      if (!(i + l < hw && tx[l] >= -1.0 && tx[l] < W && ty[l] >= -1.0 && ty[l] < H)) continue;
      int x0, y0;
      uint fa, fb;
      split(tx[l], x0, fa);
      split(ty[l], y0, fb);
      const uint q11 = (fa * fb + 32768u) >> 16u;
      const uint q10 = fa - q11, q01 = fb - q11, q00 = 65536u - fa - fb + q11;
      const uint q[4] = uint[4](q00, q10, q01, q11);
      // Neighbouring source pixels of a row usually land one pixel apart, so this pixel's left
      // taps are the previous pixel's right taps: those are held back (pend) and merged before
      // the atomic, which halves the atomics of smooth flow (integer sums: same result).
      [[unroll]] for (uint r = 0u; r < 2u; ++r) {
        const uint li = tap_index(x0, y0 + int(r)), ri = tap_index(x0 + 1, y0 + int(r));
        uint ql = q[2u * r], qr = q[2u * r + 1u];
        if (pend_i[r] == li) ql += pend_q[r];
        else if (pend_i[r] == ri) qr += pend_q[r];
        else add_at(sums, pend_i[r], pend_q[r]);
        add_at(sums, li, ql);
        pend_i[r] = ri;
        pend_q[r] = qr;
      }
    }
  }
  add_at(sums, pend_i[0], pend_q[0]);
  add_at(sums, pend_i[1], pend_q[1]);
}
