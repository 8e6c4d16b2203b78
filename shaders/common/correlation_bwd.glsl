// Correlation backward, shared by correlation_bwd_a.comp (WRT_B false: window of b) and
// correlation_bwd_b.comp (WRT_B true: window of a); see common/correlation.glsl.
#ifndef CORRELATION_BWD_GLSL
#define CORRELATION_BWD_GLSL
#include "correlation.glsl"
layout(std430, binding = 0) readonly buffer G { float gr[]; };   // upstream gradient [N,K,H,W]
layout(std430, binding = 1) readonly buffer S { float src[]; };  // b (for da) or a (for db)
layout(std430, binding = 1) readonly buffer S4 { vec4 src4[]; };
layout(std430, binding = 2) buffer DX { float dx[]; };

void main() {
  const uint g = (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * SG + gl_SubgroupID;
  if (g >= pc.subgroups) return;  // uniform over the subgroup
  const uint lane = gl_SubgroupInvocationID;
  const uint lr = lane / LC, lc = lane % LC;
  const uint xt = g % pc.xgroups, yt = (g / pc.xgroups) % pc.ygroups, n = g / (pc.xgroups * pc.ygroups);
  const int W = int(pc.W), H = int(pc.H), d = DMAX;
  const int y0 = int(yt * TR), x0 = int(xt * TC);
  const uint hw = pc.H * pc.W;

  uint poff[TY * TX];
  bool pok[TY * TX];
  // The upstream gradient in register layout (it does not depend on the channel).
  float gw[TY * TX * KR * KC];
  [[unroll]] for (uint ty = 0u; ty < TY; ++ty)
    [[unroll]] for (uint tx = 0u; tx < TX; ++tx) {
      const uint t = ty * TX + tx;
      const int qy = y0 + int(ty * LR + lr), qx = x0 + int(tx * LC + lc);
      pok[t] = qy < H && qx < W;
      poff[t] = pok[t] ? uint(qy * W + qx) : 0u;
      [[unroll]] for (uint kr = 0u; kr < KR; ++kr)
        [[unroll]] for (uint kc = 0u; kc < KC; ++kc) {
          // Window pixel p of register (kr, kc) and its displacement from the lane's pixel q.
          const int py = y0 + int(ty * LR) - d + int(kr), px = x0 + int(tx * LC) - d + int(kc);
          int ey = int(kr) - int(lr), ex = int(kc) - int(lc);  // delta + d for da (p = q + delta)
          int gy = qy, gx = qx;
          if (WRT_B) {  // db: p = q - delta, the gradient is read at p
            ey = 2 * d - ey;
            ex = 2 * d - ex;
            gy = py;
            gx = px;
          }
          const bool ok = pok[t] && ey >= 0 && ey <= 2 * d && ex >= 0 && ex <= 2 * d && gy >= 0 && gy < H &&
                          gx >= 0 && gx < W;
          const float v = gr[ok ? (n * pc.K + uint(ey) * DD + uint(ex)) * hw + uint(gy * W + gx) : 0u];
          gw[(t * KR + kr) * KC + kc] = ok ? v * pc.inv_c : 0.0;
        }
    }
  uint woff[NL];
  bool wok[NL * 4u];
  CORR_WINDOW_SETUP(y0 - d, x0 - d - int(XO), lane, woff, wok)

  uint base = n * pc.C * hw;
  for (uint c = 0u; c < pc.C; ++c, base += hw) {
    vec4 win[NL];
    CORR_WINDOW_LOAD(src, src4, base, woff, wok, win)
    // One partial sum per lane tile and register row: independent FMA chains, added in order.
    float part[TY * TX * KR];
    [[unroll]] for (uint i = 0u; i < TY * TX * KR; ++i) part[i] = 0.0;
    CORR_FOR_WINDOW_TAPS(win, part[t * KR + uint(kr)] += gw[(t * KR + uint(kr)) * KC + uint(kc)] * bv;)
    [[unroll]] for (uint t = 0u; t < TY * TX; ++t) {
      float s = 0.0;
      [[unroll]] for (uint kr = 0u; kr < KR; ++kr) s += part[t * KR + kr];
      if (!pok[t]) continue;
      const uint i = base + poff[t];
      dx[i] = pc.accumulate != 0u ? dx[i] + s : s;
    }
  }
}
#endif
