#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Winograd input transform where a tile row holds a multiple of 4 tiles and an image row a
// multiple of 4 floats: an invocation's 4 consecutive tiles of one channel then lie in one tile
// row, and their ALPHA input rows are read once as aligned vec4s, ALPHA x (M + 2) fetches in all
// where conv2d_winograd_input.comp makes 4 ALPHA^2 single-float ones (each fetch is a gather on
// lavapipe). The values and the arithmetic are that kernel's, so U has the same bits.
#include "epc.glsl"
#include "winograd.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 2) const int PW = 1;  // 0..4: the row segment starts 4 columns left
layout(push_constant) uniform InputPush { uint N, IN, H, W, TH, TW, T, TQ; int PH, PWdyn; } pc;
layout(binding = 0) uniform samplerBuffer x_t;  // [N, IN, H, W / 4] vec4
layout(std430, binding = 1) writeonly buffer U { vec4 u[]; };  // [AA, IN, TQ] of 4 tiles
const uint SEG = M + 2u;  // vec4s per input row: columns 4M qx - 4 .. 4M qx + 4M + 3
void main() {
  const uint q = gl_GlobalInvocationID.x, c = gl_GlobalInvocationID.y;
  if (q >= pc.TQ) return;
  const uint t0 = q * 4u, per = pc.TH * pc.TW;  // t0 < T: T = 4 TQ here
  const uint n = t0 / per, ty = (t0 % per) / pc.TW, tx0 = t0 % pc.TW;
  const int iy0 = int(ty * M) - pc.PH, col0 = int(tx0 * M) - 4;
  const uint w4 = pc.W / 4u, base4 = (n * pc.IN + c) * pc.H * w4;
  vec4 row[ALPHA * SEG];
  [[unroll]] for (uint a = 0u; a < ALPHA; ++a) {
    const int iy = iy0 + int(a);
    const bool rok = iy >= 0 && iy < int(pc.H);
    [[unroll]] for (uint k = 0u; k < SEG; ++k) {
      const int col = col0 + 4 * int(k);
      const bool ok = rok && col >= 0 && col < int(pc.W);
      const vec4 v = texelFetch(x_t, int(ok ? base4 + uint(iy) * w4 + uint(col) / 4u : 0u));
      row[a * SEG + k] = ok ? v : vec4(0.0);
    }
  }
  vec4 r[AA];
  [[unroll]] for (uint j = 0u; j < 4u; ++j) {
    float d[AA];  // column b of tile j: segment element 4 + M j - PW + b
    [[unroll]] for (uint a = 0u; a < ALPHA; ++a)
      [[unroll]] for (uint b = 0u; b < ALPHA; ++b) {
        const uint e = 4u + M * j - uint(PW) + b;
        d[a * ALPHA + b] = row[a * SEG + e / 4u][e % 4u];
      }
    transform_input_tile(d, r, j);
  }
  [[unroll]] for (uint xi = 0u; xi < AA; ++xi) u[(xi * pc.IN + c) * pc.TQ + q] = r[xi];
}
