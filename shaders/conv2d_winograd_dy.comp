#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Winograd output-gradient transform for the weight gradient: D[xi][o][t] = (A e A^T)[xi] of the
// M x M tile e of dy (channel o, output tile t; zero past the output's edges and past T), where
// A = (A^T)^T is ALPHA x M. One invocation per 4 consecutive tiles of one channel, stored as one
// vec4 per xi: the layout of conv2d_winograd_input.comp's U, which the product reads with it.
#include "epc.glsl"
#include "winograd.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(push_constant) uniform DyPush { uint OUT, OH, OW, TH, TW, T, TQ; } pc;
layout(binding = 0) uniform samplerBuffer dy_t;  // [N, OUT, OH, OW]
layout(std430, binding = 1) writeonly buffer D { vec4 d[]; };  // [AA, OUT, TQ] of 4 tiles
void main() {
  const uint q = gl_GlobalInvocationID.x, o = gl_GlobalInvocationID.y;
  if (q >= pc.TQ) return;
  vec4 r[AA];
  [[unroll]] for (uint j = 0u; j < 4u; ++j) {
    const uint t = q * 4u + j;
    const bool live = t < pc.T;
    const uint tt = min(t, pc.T - 1u), per = pc.TH * pc.TW;
    const uint n = tt / per, ty = (tt % per) / pc.TW, tx = tt % pc.TW;
    const uint base = (n * pc.OUT + o) * pc.OH * pc.OW;
    float e[M * M];
    [[unroll]] for (uint a = 0u; a < M; ++a)
      [[unroll]] for (uint b = 0u; b < M; ++b) {
        const uint oy = ty * M + a, ox = tx * M + b;
        const bool ok = live && oy < pc.OH && ox < pc.OW;
        const float v = texelFetch(dy_t, int(ok ? base + oy * pc.OW + ox : 0u)).x;
        e[a * M + b] = ok ? v : 0.0;
      }
    float ae[ALPHA * M];  // A e
    [[unroll]] for (uint a = 0u; a < ALPHA; ++a)
      [[unroll]] for (uint b = 0u; b < M; ++b) {
        float s = 0.0;
        [[unroll]] for (uint k = 0u; k < M; ++k) s += at(k, a) * e[k * M + b];
        ae[a * M + b] = s;
      }
    [[unroll]] for (uint a = 0u; a < ALPHA; ++a)
      [[unroll]] for (uint b = 0u; b < ALPHA; ++b) {
        float s = 0.0;
        [[unroll]] for (uint k = 0u; k < M; ++k) s += ae[a * M + k] * at(k, b);
        r[a * ALPHA + b][j] = s;
      }
  }
  [[unroll]] for (uint xi = 0u; xi < AA; ++xi) d[(xi * pc.OUT + o) * pc.TQ + q] = r[xi];
}
