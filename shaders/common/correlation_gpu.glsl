// Push constants and helpers of the correlation kernels that run on any subgroup size
// (kernel variants tiled and generic, see engine/kernel_variant.hpp): correlation_tiled*.comp
// (shared-memory tiles) and correlation_generic*.comp (one output per invocation). The block
// has the layout of CorrPush in engine/ops/correlation.cpp.
//
// out[n, (dy+d)*(2d+1) + (dx+d), y, x] = inv_c * sum_c a[n,c,y,x] * b[n,c,y+dy,x+dx], zero
// outside the image; the gradients (g = upstream gradient, delta_k = (dy, dx) of channel k):
//   da[c, q] = inv_c * sum_k g[k, q] * b[c, q + delta_k]
//   db[c, q] = inv_c * sum_k g[k, q - delta_k] * a[c, q - delta_k]
// Both backward sums are written over the source offset o = (oy, ox) in [-d, d]^2 of the
// other operand's pixel q + o: register (r, e) = (oy + d, ox + d) holds
//   da: g[k = r * (2d+1) + e, q] * inv_c,        db: g[k = (2d-r) * (2d+1) + (2d-e), q + o] * inv_c
// and the gradient is sum over r (increasing) of (sum over e (increasing) of reg * src[q + o]).
// Every kernel of every variant sums in exactly these orders (the forward: channels in order,
// then one multiply by inv_c), which is the order of the lanes8 kernels (correlation.glsl):
// all variants give the same bits. The products are added with explicit fma(): the tiled and
// generic kernels then round alike on any driver; lavapipe contracts the lanes8 kernels'
// a * b + s into the same fma (the tests compare all three bit for bit there).
#ifndef CORRELATION_GPU_GLSL
#define CORRELATION_GPU_GLSL
layout(push_constant) uniform CorrPush {
  uint N, C, H, W;
  int d;           // max displacement (= DMAX)
  uint K;          // (2d+1)^2 output channels
  float inv_c;     // 1 / C
  uint accumulate; // backward: add into the gradient
  uint xtiles;     // tiled: ceil(W / TW)
  uint ytiles;     // tiled: ceil(H / TH)
  uint groups;     // tiled: workgroups (N * ytiles * xtiles * passes); generic: invocations
} pc;

layout(constant_id = 1) const int DMAX = 4;
const uint D = uint(DMAX);
const uint DD = 2u * D + 1u;
#endif
