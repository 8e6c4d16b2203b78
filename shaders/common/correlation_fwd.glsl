// Correlation forward body, shared by correlation.comp (storage buffers) and
// correlation_texel.comp (uniform texel buffers, CORR_TEXEL); the includer declares a, b
// (binding 0, 1: CORR_A(i) reads a[i], CORR_WINDOW_LOAD reads b) and o (binding 2).
#ifndef CORRELATION_FWD_GLSL
#define CORRELATION_FWD_GLSL
#include "correlation.glsl"

void main() {
  const uint g = (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * SG + gl_SubgroupID;
  if (g >= pc.subgroups) return;  // uniform over the subgroup
  const uint lane = gl_SubgroupInvocationID;
  const uint lr = lane / LC, lc = lane % LC;
  const uint xt = g % pc.xgroups, yt = (g / pc.xgroups) % pc.ygroups, n = g / (pc.xgroups * pc.ygroups);
  const int W = int(pc.W), H = int(pc.H);
  const int y0 = int(yt * TR), x0 = int(xt * TC);
  const uint hw = pc.H * pc.W;

  // This lane's pixel in each lane tile.
  uint poff[TY * TX];
  bool pok[TY * TX];
  [[unroll]] for (uint ty = 0u; ty < TY; ++ty)
    [[unroll]] for (uint tx = 0u; tx < TX; ++tx) {
      const int y = y0 + int(ty * LR + lr), x = x0 + int(tx * LC + lc);
      pok[ty * TX + tx] = y < H && x < W;
      poff[ty * TX + tx] = pok[ty * TX + tx] ? uint(y * W + x) : 0u;
    }
  uint woff[NL];
  bool wok[NL * 4u];
  CORR_WINDOW_SETUP(y0 - DMAX, x0 - DMAX - int(XO), lane, woff, wok)

  float acc[TY * TX * KR * KC];
  [[unroll]] for (uint i = 0u; i < TY * TX * KR * KC; ++i) acc[i] = 0.0;
  uint base = n * pc.C * hw;
  for (uint c = 0u; c < pc.C; ++c, base += hw) {
    float av[TY * TX];
    [[unroll]] for (uint t = 0u; t < TY * TX; ++t) {
      const float v = CORR_A(base + poff[t]);
      av[t] = pok[t] ? v : 0.0;
    }
    vec4 win[NL];
    CORR_WINDOW_LOAD(B_F, B_F4, base, woff, wok, win)
    CORR_FOR_WINDOW_TAPS(win, acc[(t * KR + uint(kr)) * KC + uint(kc)] += av[t] * bv;)
  }

  [[unroll]] for (uint t = 0u; t < TY * TX; ++t) {
    if (!pok[t]) continue;
    [[unroll]] for (uint ey = 0u; ey < DD; ++ey)
      [[unroll]] for (uint ex = 0u; ex < DD; ++ex) {
        // Lane (lr, lc) keeps displacement (ey - d, ex - d) in register (ey + lr, ex + lc).
        float v = acc[(t * KR + ey) * KC + ex];
        [[unroll]] for (uint l = 1u; l < 8u; ++l)
          if (lane == l) v = acc[(t * KR + ey + l / LC) * KC + ex + l % LC];
        o[(n * pc.K + ey * DD + ex) * hw + poff[t]] = v * pc.inv_c;
      }
  }
}
#endif
