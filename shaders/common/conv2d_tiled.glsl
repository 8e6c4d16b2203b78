// Shared-memory tiled GEMM core of the conv2d_tiled* kernels (implicit GEMM: the operand
// tiles are gathered from the tensors on the fly, see each kernel). No subgroup operation
// anywhere, so the kernels are correct for every subgroup size; the local size T is a
// specialization constant (a multiple of 64 chosen by the host) and is used as such, never
// through gl_WorkGroupSize (which reads 1 on lavapipe).
//
// One workgroup computes a BM x BN tile of C = A B (A: M x K, B: K x N) in K steps of BK:
//   - every invocation loads EA elements of the next A tile and EB of the next B tile into
//     registers (global loads, issued before the FMAs of the current step: latency hidden),
//     then stores them into the other half of the double-buffered shared tiles; one barrier
//     per K step;
//   - invocation (ty, tx) owns a TM x TN micro-tile of register accumulators; its rows are
//     TM/4 runs of 4 strided by 4*RT, its columns TN/4 runs of 4 strided by 4*CT, so a warp's
//     vec4 shared reads are contiguous (conflict-free) and each run is one vec4 read.
// Tiles are stored k-major (As[k][m], Bs[k][n]) with one vec4 of padding per row, so that
// stores of k-fastest loaders (consecutive invocations, consecutive k) hit different banks.
// Summation order per output is fixed (K steps in order, k in order within a step).
#ifndef CONV2D_TILED_GLSL
#define CONV2D_TILED_GLSL

layout(local_size_x_id = 0) in;
layout(constant_id = 0) const uint T = 128;   // invocations per workgroup (== RT * CT)
layout(constant_id = 1) const uint BM = 64;
layout(constant_id = 2) const uint BN = 128;
layout(constant_id = 3) const uint BK = 8;
layout(constant_id = 4) const uint TM = 8;    // 4 or 8
layout(constant_id = 5) const uint TN = 8;    // 4 or 8
const uint RT = BM / TM;                      // invocation rows
const uint CT = BN / TN;                      // invocation columns
const uint SA = BM / 4u + 1u;                 // vec4 row stride of As (one vec4 of padding)
const uint SB = BN / 4u + 1u;
const uint EA = (BM * BK + T - 1u) / T;       // A elements per invocation and K step
const uint EB = (BK * BN) / T;                // B elements (the host makes T divide BK * BN)

shared vec4 As[2u * BK * SA];
shared vec4 Bs[2u * BK * SB];

vec4 acc[TM * TN / 4u];  // acc[r * TN/4 + j]: row r, columns of run j

void store_a(uint buf, uint k, uint m, float v) { As[(buf * BK + k) * SA + m / 4u][m % 4u] = v; }
void store_b(uint buf, uint k, uint n, float v) { Bs[(buf * BK + k) * SB + n / 4u][n % 4u] = v; }

void tile_clear() {
  [[unroll]] for (uint i = 0u; i < TM * TN / 4u; ++i) acc[i] = vec4(0.0);
}

// acc += As[buf] * Bs[buf] for invocation (ty, tx).
void tile_fma(uint buf, uint ty, uint tx) {
  [[unroll]] for (uint k = 0u; k < BK; ++k) {
    vec4 a[TM / 4u], b[TN / 4u];
    [[unroll]] for (uint i = 0u; i < TM / 4u; ++i) a[i] = As[(buf * BK + k) * SA + i * RT + ty];
    [[unroll]] for (uint j = 0u; j < TN / 4u; ++j) b[j] = Bs[(buf * BK + k) * SB + j * CT + tx];
    [[unroll]] for (uint r = 0u; r < TM; ++r)
      [[unroll]] for (uint j = 0u; j < TN / 4u; ++j) acc[r * (TN / 4u) + j] = fma(vec4(a[r / 4u][r % 4u]), b[j], acc[r * (TN / 4u) + j]);
  }
}

// Tile row (column) of micro-tile row r (column c) of invocation ty (tx).
uint tile_row(uint ty, uint r) { return (r / 4u) * (4u * RT) + ty * 4u + r % 4u; }
uint tile_col(uint tx, uint c) { return (c / 4u) * (4u * CT) + tx * 4u + c % 4u; }

#endif
