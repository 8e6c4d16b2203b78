#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Gradient of conv2d for its input as a shared-memory tiled implicit GEMM (a gather: no
// atomics), for any subgroup size; also the forward pass of conv_transpose2d.
//   dx[n,c,iy,ix] = sum over (oc, ky, kx) of w[oc,c,ky,kx] * dy[n,oc,oy,ox]
//   where iy + PH - ky*DH = oy*SH (and likewise for x) with 0 <= oy < OH.
// Phase split: the pixels are grouped by (iy mod SH, ix mod SW); within a phase the taps
// that reach a pixel are the same for every pixel, ky = ky0 + j*TSY (TSY = SH / gcd(SH, DH),
// ky0 found per phase below), and their output row is oy = oy0(iy) - j*OSY (OSY = DH / gcd).
// So each phase is a dense GEMM without the zero taps of a stride > 1 (a 4x4 stride-2
// kernel: 4 of 16 taps per pixel):
//   M = C, N = the phase's pixels (n, iy, ix), K = OC * NTY * NTX,
//   k = (oc*NTY + jy)*NTX + jx; NTY = ceil(KH / TSY) taps per phase at most (phases of
//   fewer taps, e.g. 3x3 stride 2, see their extra taps as zero).
// A phase that no tap reaches (possible with dilation) has K = 0 and writes zeros.
// Grid: x (wrapping into z) over pixel tiles of the largest phase, y over (phase, channel tile).
#include "conv2d_push.glsl"
#include "conv2d_tiled.glsl"
layout(constant_id = 6) const uint KH_ = 3;
layout(constant_id = 7) const uint KW_ = 3;
layout(constant_id = 8) const uint NTY = 3;   // taps per phase (upper bound), rows
layout(constant_id = 9) const uint NTX = 3;   // and columns
layout(constant_id = 10) const uint TSY = 1;  // kernel-row step between the taps of a phase
layout(constant_id = 11) const uint TSX = 1;
layout(constant_id = 12) const uint OSY = 1;  // output-row step between them
layout(constant_id = 13) const uint OSX = 1;
const uint NT = NTY * NTX;
const uint NCOL = BN >= T ? BN / T : 1u;

layout(std430, binding = 0) readonly buffer DY { float dy[]; };
layout(std430, binding = 1) readonly buffer Wt { float w[]; };
layout(std430, binding = 2) buffer DX { float dx[]; };

uint m0, n0, K, ky0, kx0;
int col_oy[NCOL], col_ox[NCOL];  // output pixel of the column's first tap (may be outside)
uint col_base[NCOL];             // offset of its image in dy
bool col_ok[NCOL];
float ra[EA], rb[EB];

uint b_col(uint tid, uint i) { return BN >= T ? tid + (i % NCOL) * T : tid % BN; }
uint b_row(uint tid, uint i) { return BN >= T ? i / NCOL : tid / BN + i * (T / BN); }

void load_tiles(uint tid, uint k0) {
  [[unroll]] for (uint i = 0u; i < EA; ++i) {
    const uint e = tid + i * T;
    const uint c = m0 + e / BK, k = k0 + e % BK;
    const uint oc = k / NT, t = k % NT;
    const uint ky = ky0 + (t / NTX) * TSY, kx = kx0 + (t % NTX) * TSX;
    float v = 0.0;
    if (e < BM * BK && c < pc.C && k < K && ky < KH_ && kx < KW_) v = w[((oc * pc.C + c) * KH_ + ky) * KW_ + kx];
    ra[i] = v;
  }
  const uint OHW = pc.OH * pc.OW;
  [[unroll]] for (uint i = 0u; i < EB; ++i) {
    const uint q = BN >= T ? i % NCOL : 0u;
    const uint k = k0 + b_row(tid, i);
    const uint oc = k / NT, t = k % NT;
    const uint jy = t / NTX, jx = t % NTX;
    float v = 0.0;
    if (col_ok[q] && k < K && ky0 + jy * TSY < KH_ && kx0 + jx * TSX < KW_) {
      const int oy = col_oy[q] - int(jy * OSY), ox = col_ox[q] - int(jx * OSX);
      if (uint(oy) < pc.OH && uint(ox) < pc.OW) v = dy[col_base[q] + oc * OHW + uint(oy) * pc.OW + uint(ox)];
    }
    rb[i] = v;
  }
}

void store_tiles(uint tid, uint buf) {
  [[unroll]] for (uint i = 0u; i < EA; ++i) {
    const uint e = tid + i * T;
    if (e < BM * BK) store_a(buf, e % BK, e / BK, ra[i]);
  }
  [[unroll]] for (uint i = 0u; i < EB; ++i) store_b(buf, b_row(tid, i), b_col(tid, i), rb[i]);
}

// First kernel tap (< step) whose offset tap*dil is congruent to r modulo s, or -1.
int first_tap(uint r, uint s, uint dil, uint step) {
  for (uint t = 0u; t < step; ++t)
    if ((t * dil) % s == r) return int(t);
  return -1;
}

void main() {
  const uint tid = gl_LocalInvocationID.x;
  const uint mtiles = (pc.C + BM - 1u) / BM;
  const uint phase = gl_WorkGroupID.y / mtiles;
  const uint py = phase / pc.SW, px = phase % pc.SW;
  const uint HP = pc.H > py ? (pc.H - py + pc.SH - 1u) / pc.SH : 0u;
  const uint WP = pc.W > px ? (pc.W - px + pc.SW - 1u) / pc.SW : 0u;
  const uint PP = HP * WP, NP = pc.N * PP;
  n0 = (gl_WorkGroupID.z * gl_NumWorkGroups.x + gl_WorkGroupID.x) * BN;
  if (n0 >= NP) return;  // this phase has fewer pixel tiles (or a wrapped grid's end)
  m0 = (gl_WorkGroupID.y % mtiles) * BM;
  const int ry = ((int(py) + pc.PH) % int(pc.SH) + int(pc.SH)) % int(pc.SH);
  const int rx = ((int(px) + pc.PW) % int(pc.SW) + int(pc.SW)) % int(pc.SW);
  const int fy = first_tap(uint(ry), pc.SH, pc.DH, TSY), fx = first_tap(uint(rx), pc.SW, pc.DW, TSX);
  ky0 = uint(max(fy, 0));
  kx0 = uint(max(fx, 0));
  K = (fy < 0 || fx < 0) ? 0u : pc.OC * NT;
  [[unroll]] for (uint q = 0u; q < NCOL; ++q) {
    const uint p = n0 + b_col(tid, q);
    const uint n = p / PP, pix = p % PP;
    const uint iy = py + (pix / WP) * pc.SH, ix = px + (pix % WP) * pc.SW;
    col_ok[q] = p < NP;
    // Exact divisions: iy + PH - ky0*DH is a multiple of SH by the choice of ky0.
    col_oy[q] = (int(iy) + pc.PH - int(ky0 * pc.DH)) / int(pc.SH);
    col_ox[q] = (int(ix) + pc.PW - int(kx0 * pc.DW)) / int(pc.SW);
    col_base[q] = n * pc.OC * pc.OH * pc.OW;
  }

  const uint ty = tid / CT, tx = tid % CT;
  tile_clear();
  const uint steps = (K + BK - 1u) / BK;
  if (steps > 0u) {
    load_tiles(tid, 0u);
    store_tiles(tid, 0u);
    barrier();
  }
  for (uint s = 0u; s < steps; ++s) {
    const uint buf = s & 1u;
    const bool more = s + 1u < steps;
    if (more) load_tiles(tid, (s + 1u) * BK);
    tile_fma(buf, ty, tx);
    if (more) store_tiles(tid, buf ^ 1u);
    barrier();
  }

  const uint HW = pc.H * pc.W;
  uint obase[TN];
  bool ook[TN];
  [[unroll]] for (uint j = 0u; j < TN; ++j) {
    const uint p = n0 + tile_col(tx, j);
    const uint pix = p % PP;
    ook[j] = p < NP;
    obase[j] = (p / PP) * pc.C * HW + (py + (pix / WP) * pc.SH) * pc.W + px + (pix % WP) * pc.SW;
  }
  [[unroll]] for (uint r = 0u; r < TM; ++r) {
    const uint c = m0 + tile_row(ty, r);
    if (c >= pc.C) continue;
    [[unroll]] for (uint j = 0u; j < TN; ++j) {
      if (!ook[j]) continue;
      const uint i = obase[j] + c * HW;
      float v = acc[r * (TN / 4u) + j / 4u][j % 4u];
      if ((pc.flags & CONV_ACCUMULATE) != 0u) v += dx[i];
      dx[i] = v;
    }
  }
}
