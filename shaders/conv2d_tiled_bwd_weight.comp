#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Gradient of conv2d for its weights as a shared-memory tiled GEMM, for any subgroup size:
//   dw[oc, j] = sum over pixels (n, oy, ox) of dy[n,oc,oy,ox] * x[n, c, oy*SH-PH+ky*DH, ox*SW-PW+kx*DW]
//   M = OC, N = C*KH*KW (j = (c*KH + ky)*KW + kx), K = the output pixels of this split.
// Split-K: workgroup z reduces the output rows (n, oy) [z*split_rows, (z+1)*split_rows) in
// order, BK pixels of one row per K step (rows are not merged: the row tail of a step reads
// zeros), and writes split z's slice of the partial buffer, which conv2d_bwd_weight_reduce
// sums in split order (and adds to dw when accumulating): no atomics, the same bits on
// every run. Both tiles are loaded pixel-fastest: consecutive invocations read consecutive
// pixels of dy and of x (coalesced; stride SW for x).
// Grid: x over column tiles (j), y over channel tiles (oc), z over splits.
#include "conv2d_push.glsl"
#include "conv2d_tiled.glsl"
layout(constant_id = 6) const uint KH_ = 3;
layout(constant_id = 7) const uint KW_ = 3;
const uint KK = KH_ * KW_;

layout(std430, binding = 0) readonly buffer DY { float dy[]; };
layout(std430, binding = 1) readonly buffer X { float x[]; };
layout(std430, binding = 2) writeonly buffer Part { float part[]; };  // [splits][OC*C*KH*KW]

uint m0, n0, CKK, chunks, row0;
// Per B element of this invocation: its column j decoded (fixed over the whole reduction).
uint j_off[EB];  // c * H * W
int j_y[EB], j_x[EB];  // ky*DH - PH, kx*DW - PW
bool j_ok[EB];
float ra[EA], rb[EB];

void load_tiles(uint tid, uint s) {
  const uint row = row0 + s / chunks, ox0 = (s % chunks) * BK;
  const uint n = row / pc.OH, oy = row % pc.OH;
  const uint dy_row = n * pc.OC * pc.OH * pc.OW + oy * pc.OW;
  [[unroll]] for (uint i = 0u; i < EA; ++i) {
    const uint e = tid + i * T;
    const uint m = m0 + e / BK, ox = ox0 + e % BK;
    float v = 0.0;
    if (e < BM * BK && m < pc.OC && ox < pc.OW) v = dy[dy_row + m * pc.OH * pc.OW + ox];
    ra[i] = v;
  }
  const uint ox = ox0 + tid % BK;
  const uint x_img = n * pc.C * pc.H * pc.W;
  [[unroll]] for (uint i = 0u; i < EB; ++i) {
    const int iy = int(oy * pc.SH) + j_y[i], ix = int(ox * pc.SW) + j_x[i];
    float v = 0.0;
    if (j_ok[i] && ox < pc.OW && uint(iy) < pc.H && uint(ix) < pc.W)
      v = x[x_img + j_off[i] + uint(iy) * pc.W + uint(ix)];
    rb[i] = v;
  }
}

void store_tiles(uint tid, uint buf) {
  [[unroll]] for (uint i = 0u; i < EA; ++i) {
    const uint e = tid + i * T;
    if (e < BM * BK) store_a(buf, e % BK, e / BK, ra[i]);
  }
  [[unroll]] for (uint i = 0u; i < EB; ++i) store_b(buf, tid % BK, tid / BK + i * (T / BK), rb[i]);
}

void main() {
  const uint tid = gl_LocalInvocationID.x;
  CKK = pc.C * KK;
  m0 = gl_WorkGroupID.y * BM;
  n0 = gl_WorkGroupID.x * BN;
  const uint split = gl_WorkGroupID.z;
  row0 = split * pc.split_rows;
  const uint row1 = min(row0 + pc.split_rows, pc.N * pc.OH);
  chunks = (pc.OW + BK - 1u) / BK;
  const uint steps = (row1 - row0) * chunks;  // > 0: the host makes every split non-empty
  [[unroll]] for (uint i = 0u; i < EB; ++i) {
    const uint j = n0 + tid / BK + i * (T / BK);
    const uint c = j / KK, t = j % KK;
    j_ok[i] = j < CKK;
    j_off[i] = c * pc.H * pc.W;
    j_y[i] = int((t / KW_) * pc.DH) - pc.PH;
    j_x[i] = int((t % KW_) * pc.DW) - pc.PW;
  }

  const uint ty = tid / CT, tx = tid % CT;
  tile_clear();
  load_tiles(tid, 0u);
  store_tiles(tid, 0u);
  barrier();
  for (uint s = 0u; s < steps; ++s) {
    const uint buf = s & 1u;
    const bool more = s + 1u < steps;
    if (more) load_tiles(tid, s + 1u);
    tile_fma(buf, ty, tx);
    if (more) store_tiles(tid, buf ^ 1u);
    barrier();
  }

  const uint total = pc.OC * CKK;
  [[unroll]] for (uint r = 0u; r < TM; ++r) {
    const uint m = m0 + tile_row(ty, r);
    if (m >= pc.OC) continue;
    [[unroll]] for (uint jj = 0u; jj < TN; ++jj) {
      const uint j = n0 + tile_col(tx, jj);
      if (j < CKK) part[split * total + m * CKK + j] = acc[r * (TN / 4u) + jj / 4u][jj % 4u];
    }
  }
}
