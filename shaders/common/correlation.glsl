// Push constants and tile geometry shared by the correlation (PWC-Net cost volume) shaders;
// the block must match CorrPush in engine/ops/correlation.cpp.
//
// out[n, (dy+d)*(2d+1) + (dx+d), y, x] = inv_c * sum_c a[n,c,y,x] * b[n,c,y+dy,x+dx], zero
// outside the image.
//
// Lane layout (8-lane subgroups, as on lavapipe). A subgroup owns a tile of TY x TX "lane
// tiles" of LR x LC = 8 pixels, lane (lr, lc) holding pixel (lr, lc) of each. Per channel,
// the window of the other operand that the tile can reach (TR + 2d rows, TC + 2d (+ XO)
// columns) is loaded once, cooperatively, as vec4s (lane l loads vec4s l, l + 8, ...), and
// every window value is handed to all lanes with subgroupShuffle at a constant index (one
// vector permute on lavapipe, while a buffer load is a per-lane loop: loads are what costs).
// Window value at register (kr, kc) of a lane tile (kr in [0, 2d+LR), kc in [0, 2d+LC))
// pairs with the lane's own pixel at displacement (kr - d - lr, kc - d - lc): lane-dependent,
// so each lane keeps the full (2d+LR) x (2d+LC) register grid of which (2d+1)^2 entries are
// its own (81 of 120 for d = 4 and 2 x 4 lane tiles).
//
// Forward: register (kr, kc) accumulates a(pixel) * window. Backward: the same window
// products, weighted by the upstream gradient arranged in the same register grid once per
// tile (it does not depend on the channel), sum to the gradient of one pixel and channel:
//   da[c, q] = inv_c * sum_k g[k, q] * b[c, q + delta_k]        (window of b)
//   db[c, q] = inv_c * sum_k g[k, q - delta_k] * a[c, q - delta_k]  (window of a)
// Sums run in a fixed order (no atomics): the same bits on every run.
#ifndef CORRELATION_GLSL
#define CORRELATION_GLSL
layout(push_constant) uniform CorrPush {
  uint N, C, H, W;
  int d;          // max displacement
  uint K;         // (2d+1)^2 output channels
  float inv_c;    // 1 / C
  uint accumulate;
  uint xgroups;   // ceil(W / TC)
  uint ygroups;   // ceil(H / TR)
  uint subgroups; // N * xgroups * ygroups
} pc;

layout(local_size_x_id = 0) in;
layout(constant_id = 1) const int DMAX = 4;     // d
layout(constant_id = 2) const uint LR = 2u;     // lane tile rows (LR * LC = 8)
layout(constant_id = 3) const uint LC = 4u;     // lane tile columns
layout(constant_id = 4) const uint TY = 1u;     // lane tiles per subgroup, vertically
layout(constant_id = 5) const uint TX = 1u;     // lane tiles per subgroup, horizontally
layout(constant_id = 6) const uint SG = 8u;     // subgroups per workgroup
layout(constant_id = 7) const bool VEC4 = true; // W % 4 == 0: window rows are loaded as vec4
const uint D = uint(DMAX);
const uint DD = 2u * D + 1u;
const uint TR = TY * LR, TC = TX * LC;          // pixel tile of a subgroup
const uint KR = 2u * D + LR, KC = 2u * D + LC;  // register grid of a lane tile
const uint XO = 4u * ((D + 3u) / 4u) - D;       // window starts XO columns left of x0 - d (vec4 alignment)
const uint WR = TR + 2u * D;                    // window rows
const uint WV = (TC + 2u * D + XO + 3u) / 4u;   // window columns / 4
const uint NV = WR * WV;                        // vec4s in the window
const uint NL = (NV + 7u) / 8u;                 // window vec4 loads per lane

// Where this lane's window vec4s come from: vec4 v = m * 8 + lane is window row v / WV,
// columns 4 * (v % WV) .. + 3 (offsets within a channel plane; 0 and !ok outside the image).
// (Macros rather than functions: arrays sized by specialization constants do not survive as
// function parameters.)
#define CORR_WINDOW_SETUP(ys, xs, lane, woff, wok)                                                  \
  [[unroll]] for (uint m_ = 0u; m_ < NL; ++m_) {                                                   \
    const uint v_ = m_ * 8u + (lane);                                                             \
    const int y_ = (ys) + int(v_ / WV), x_ = (xs) + int(4u * (v_ % WV));                           \
    const bool row_ = v_ < NV && y_ >= 0 && y_ < int(pc.H);                                       \
    woff[m_] = row_ && x_ >= 0 && x_ < int(pc.W) ? uint(y_ * int(pc.W) + x_) : 0u;                \
    [[unroll]] for (uint e_ = 0u; e_ < 4u; ++e_)                                                  \
      wok[m_ * 4u + e_] = row_ && x_ + int(e_) >= 0 && x_ + int(e_) < int(pc.W);                  \
  }
// Loads the window of channel plane `base` of buffer F (float view) / F4 (vec4 view): storage
// buffers, or, with CORR_TEXEL defined, one uniform texel buffer passed as both (an RGBA32F
// view when VEC4, else R32F).
#ifdef CORR_TEXEL
#define CORR_LD4(F4, i) texelFetch(F4, int(i))
#define CORR_LD1(F, i) texelFetch(F, int(i)).x
#else
#define CORR_LD4(F4, i) F4[i]
#define CORR_LD1(F, i) F[i]
#endif
#define CORR_WINDOW_LOAD(F, F4, base, woff, wok, win)                                               \
  [[unroll]] for (uint m_ = 0u; m_ < NL; ++m_) {                                                   \
    if (VEC4) {                                                                                   \
      const vec4 v_ = CORR_LD4(F4, ((base) + woff[m_]) / 4u);                                     \
      win[m_] = wok[m_ * 4u] ? v_ : vec4(0.0);                                                    \
    } else {                                                                                      \
      [[unroll]] for (uint e_ = 0u; e_ < 4u; ++e_) {                                              \
        const float v_ = CORR_LD1(F, wok[m_ * 4u + e_] ? (base) + woff[m_] + e_ : (base));        \
        win[m_][e_] = wok[m_ * 4u + e_] ? v_ : 0.0;                                               \
      }                                                                                           \
    }                                                                                             \
  }
// Every product of one channel's window with a register: runs BODY for each window value bv
// (row wr, column wc, handed over by subgroupShuffle) and each lane tile t = ty * TX + tx and
// register (kr, kc) it lands on. The forward accumulates there, the backward sums gradients.
#define CORR_FOR_WINDOW_TAPS(win, BODY)                                                             \
  [[unroll]] for (uint wr = 0u; wr < WR; ++wr)                                                    \
    [[unroll]] for (uint wc = XO; wc < XO + TC + 2u * D; ++wc) {                                  \
      const uint v = wr * WV + wc / 4u;                                                           \
      const float bv = subgroupShuffle(win[v / 8u][wc % 4u], v % 8u);                             \
      [[unroll]] for (uint ty = 0u; ty < TY; ++ty) {                                              \
        const int kr = int(wr) - int(ty * LR);                                                    \
        if (kr < 0 || kr >= int(KR)) continue;                                                    \
        [[unroll]] for (uint tx = 0u; tx < TX; ++tx) {                                            \
          const int kc = int(wc) - int(XO) - int(tx * LC);                                        \
          if (kc < 0 || kc >= int(KC)) continue;                                                  \
          const uint t = ty * TX + tx;                                                            \
          BODY                                                                                    \
        }                                                                                         \
      }                                                                                           \
    }
#endif
