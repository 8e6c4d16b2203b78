#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// conv2d forward as a shared-memory tiled implicit GEMM, for any subgroup size (the GPU
// kernel; see common/conv2d_tiled.glsl for the tile loop):
//   y[oc, p] = sum_k w[oc, k] * B[k, p],  M = OC, N = N*OH*OW pixels, K = C*KH*KW,
//   k = (c*KH + ky)*KW + kx (the weights' OIHW order: A rows are contiguous in memory),
//   B[k, p] = x[n, c, oy*SH - PH + ky*DH, ox*SW - PW + kx*DW] (0 outside the input),
// im2col done on the fly while the B tile is loaded: consecutive invocations take
// consecutive pixels (coalesced), each invocation keeps its columns' pixel decoded.
// KH and KW are specialization constants so that the tap decode divides by constants.
// Grid: x (wrapping into z past the device's limit) over pixel tiles, y over channel tiles.
#include "conv2d_push.glsl"
#include "conv2d_tiled.glsl"
layout(constant_id = 6) const uint KH_ = 3;
layout(constant_id = 7) const uint KW_ = 3;
const uint KK = KH_ * KW_;
// B columns per invocation (the host makes one of BN, T a multiple of the other).
const uint NCOL = BN >= T ? BN / T : 1u;

layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 1) readonly buffer Wt { float w[]; };
layout(std430, binding = 2) readonly buffer Bias { float bias[]; };
layout(std430, binding = 3) buffer Y { float y[]; };

uint m0, n0, K;
int col_y[NCOL], col_x[NCOL];  // top-left input tap of the column's pixel
uint col_base[NCOL];           // offset of its image in x
bool col_ok[NCOL];
float ra[EA], rb[EB];

uint b_col(uint tid, uint i) { return BN >= T ? tid + (i % NCOL) * T : tid % BN; }
uint b_row(uint tid, uint i) { return BN >= T ? i / NCOL : tid / BN + i * (T / BN); }

void load_tiles(uint tid, uint k0) {
  [[unroll]] for (uint i = 0u; i < EA; ++i) {
    const uint e = tid + i * T;
    const uint m = m0 + e / BK, k = k0 + e % BK;
    float v = 0.0;
    if (e < BM * BK && m < pc.OC && k < K) v = w[m * K + k];
    ra[i] = v;
  }
  [[unroll]] for (uint i = 0u; i < EB; ++i) {
    const uint q = BN >= T ? i % NCOL : 0u;
    const uint k = k0 + b_row(tid, i);
    float v = 0.0;
    if (col_ok[q] && k < K) {
      const uint c = k / KK, t = k % KK;
      const int iy = col_y[q] + int((t / KW_) * pc.DH), ix = col_x[q] + int((t % KW_) * pc.DW);
      if (uint(iy) < pc.H && uint(ix) < pc.W) v = x[col_base[q] + (c * pc.H + uint(iy)) * pc.W + uint(ix)];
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

void main() {
  const uint tid = gl_LocalInvocationID.x;
  const uint OHW = pc.OH * pc.OW, NP = pc.N * OHW;
  K = pc.C * KK;
  n0 = (gl_WorkGroupID.z * gl_NumWorkGroups.x + gl_WorkGroupID.x) * BN;
  if (n0 >= NP) return;  // past the last tile of a wrapped grid: the whole workgroup
  m0 = gl_WorkGroupID.y * BM;
  [[unroll]] for (uint q = 0u; q < NCOL; ++q) {
    const uint p = n0 + b_col(tid, q);
    const uint n = p / OHW, pix = p % OHW;
    col_ok[q] = p < NP;
    col_y[q] = int((pix / pc.OW) * pc.SH) - pc.PH;
    col_x[q] = int((pix % pc.OW) * pc.SW) - pc.PW;
    col_base[q] = n * pc.C * pc.H * pc.W;
  }

  const uint ty = tid / CT, tx = tid % CT;
  tile_clear();
  const uint steps = (K + BK - 1u) / BK;
  load_tiles(tid, 0u);
  store_tiles(tid, 0u);
  barrier();
  for (uint s = 0u; s < steps; ++s) {
    const uint buf = s & 1u;
    const bool more = s + 1u < steps;
    if (more) load_tiles(tid, (s + 1u) * BK);  // global loads in flight during the FMAs
    tile_fma(buf, ty, tx);
    if (more) store_tiles(tid, buf ^ 1u);
    barrier();
  }

  uint ybase[TN];
  bool yok[TN];
  [[unroll]] for (uint j = 0u; j < TN; ++j) {
    const uint p = n0 + tile_col(tx, j);
    yok[j] = p < NP;
    ybase[j] = (p / OHW) * pc.OC * OHW + p % OHW;
  }
  [[unroll]] for (uint r = 0u; r < TM; ++r) {
    const uint m = m0 + tile_row(ty, r);
    if (m >= pc.OC) continue;
    const float b = (pc.flags & CONV_HAS_BIAS) != 0u ? bias[m] : 0.0;
    [[unroll]] for (uint j = 0u; j < TN; ++j) {
      if (!yok[j]) continue;
      const uint i = ybase[j] + m * OHW;
      float v = acc[r * (TN / 4u) + j / 4u][j % 4u] + b;
      if ((pc.flags & CONV_ACCUMULATE) != 0u) v += y[i];
      y[i] = conv_activate(v);
    }
  }
}
