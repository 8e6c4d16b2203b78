#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Winograd input transform: U[xi][c][t] = (B^T d B)[xi] of the ALPHA x ALPHA input tile d of
// channel c under output tile t (tiles numbered over images, tile rows, tile columns; past T
// zero). One invocation per 4 consecutive tiles of one channel, stored as one vec4 per xi.
#include "epc.glsl"
#include "winograd.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(push_constant) uniform InputPush { uint N, IN, H, W, TH, TW, T, TQ; int PH, PW; } pc;
layout(binding = 0) uniform samplerBuffer x_t;  // [N, IN, H, W]
layout(std430, binding = 1) writeonly buffer U { vec4 u[]; };  // [AA, IN, TQ] of 4 tiles
void main() {
  const uint q = gl_GlobalInvocationID.x, c = gl_GlobalInvocationID.y;
  if (q >= pc.TQ) return;
  vec4 r[AA];
  [[unroll]] for (uint j = 0u; j < 4u; ++j) {
    const uint t = q * 4u + j;
    const bool live = t < pc.T;
    const uint tt = min(t, pc.T - 1u), per = pc.TH * pc.TW;
    const uint n = tt / per, ty = (tt % per) / pc.TW, tx = tt % pc.TW;
    const int iy0 = int(ty * M) - pc.PH, ix0 = int(tx * M) - pc.PW;
    const uint base = (n * pc.IN + c) * pc.H * pc.W;
    float d[AA];
    [[unroll]] for (uint a = 0u; a < ALPHA; ++a)
      [[unroll]] for (uint b = 0u; b < ALPHA; ++b) {
        const int iy = iy0 + int(a), ix = ix0 + int(b);
        const bool ok = live && iy >= 0 && iy < int(pc.H) && ix >= 0 && ix < int(pc.W);
        const float val = texelFetch(x_t, int(ok ? base + uint(iy) * pc.W + uint(ix) : 0u)).x;
        d[a * ALPHA + b] = ok ? val : 0.0;
      }
    transform_input_tile(d, r, j);
  }
  [[unroll]] for (uint xi = 0u; xi < AA; ++xi) u[(xi * pc.IN + c) * pc.TQ + q] = r[xi];
}
