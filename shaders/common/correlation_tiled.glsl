// Shared-memory tiled correlation kernels (kernel variant tiled, the choice for GPUs), no
// subgroup operation: correct for any subgroup size. Included by correlation_tiled.comp
// (forward) and correlation_tiled_bwd_{a,b}.comp (common/correlation_tiled_bwd.glsl).
//
// A workgroup of TW x TH invocations owns a TW x TH pixel tile, one pixel per invocation
// (lx = consecutive pixels of a row: coalesced global loads and stores, conflict-free
// shared-memory reads). Per chunk of CC channels, the workgroup loads the window of the
// other operand that its tile reaches (tile + halo) into shared memory, zero outside the
// image and past C; each invocation then reads its (2d+1)-wide window rows from there and
// keeps its sums in registers:
//   forward: RB displacement rows x (2d+1) accumulators per pass (a pass = a workgroup of
//            its own; more than one pass only for large d, to bound the registers), a read
//            from global memory directly (each a value has exactly one reader);
//   backward: the upstream-gradient terms of RB source-offset rows in registers (all of
//            them, loaded once, when (2d+1)^2 fits; else reloaded per chunk and row chunk),
//            CC gradient sums.
// Local size = TW * TH through a constant (gl_WorkGroupSize reads 1 on lavapipe); the C++
// side keeps it a multiple of 32 and within maxComputeWorkGroupInvocations, and CC within
// maxComputeSharedMemorySize.
#ifndef CORRELATION_TILED_GLSL
#define CORRELATION_TILED_GLSL
#include "correlation_gpu.glsl"
layout(local_size_x_id = 0) in;               // TW * TH
layout(constant_id = 2) const uint TW = 32u;  // tile columns
layout(constant_id = 3) const uint TH = 8u;   // tile rows
layout(constant_id = 4) const uint CC = 8u;   // channels per shared-memory chunk
layout(constant_id = 5) const uint RB = 9u;   // register rows: forward per pass, backward per row chunk
const uint NT = TW * TH;
const uint WW = TW + 2u * D;                  // window columns

// Fills win[CC][WR][WW] with channels c0 .. c0 + CC - 1 of image n of src, window pixel
// (0, 0) at image (wy0, wx0): zero outside the image and past C. Consecutive invocations
// load consecutive pixels of a row.
#define CORR_TILED_LOAD(src, win, WR, n, c0, wy0, wx0, lid)                                        \
  for (uint i_ = (lid); i_ < CC * (WR) * WW; i_ += NT) {                                         \
    const uint cc_ = i_ / ((WR) * WW), r_ = i_ % ((WR) * WW);                                     \
    const int y_ = (wy0) + int(r_ / WW), x_ = (wx0) + int(r_ % WW);                               \
    const uint c_ = (c0) + cc_;                                                                  \
    const bool ok_ = c_ < pc.C && y_ >= 0 && y_ < int(pc.H) && x_ >= 0 && x_ < int(pc.W);         \
    const float v_ = src[ok_ ? (((n) * pc.C + c_) * pc.H + uint(y_)) * pc.W + uint(x_) : 0u];      \
    win[i_] = ok_ ? v_ : 0.0;                                                                    \
  }

// The tile of workgroup g (after the pass index is taken off) and this invocation's pixel.
#define CORR_TILED_PIXEL(t)                                                                      \
  const uint lid = gl_LocalInvocationID.x;                                                       \
  const uint lx = lid % TW, ly = lid / TW;                                                       \
  const uint xt = (t) % pc.xtiles, yt = ((t) / pc.xtiles) % pc.ytiles;                           \
  const uint n = (t) / (pc.xtiles * pc.ytiles);                                                  \
  const uint x = xt * TW + lx, y = yt * TH + ly;                                                 \
  const bool inside = x < pc.W && y < pc.H;                                                      \
  const uint hw = pc.H * pc.W, q = inside ? y * pc.W + x : 0u;
#endif
