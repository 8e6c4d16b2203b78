#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Winograd output transform: the M x M outputs of 4 consecutive tiles of channel o,
// Y = A^T m A, plus bias, then the conv's activation (or added to y).
#include "epc.glsl"
#include "winograd.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 2) const uint ACCUMULATE = 0u;
layout(push_constant) uniform OutputPush { uint OUT, OH, OW, TH, TW, T, TQ, OUTP, flags; float slope; } pc;
layout(binding = 0) uniform samplerBuffer m_t;  // [AA, OUTP, TQ] vec4
layout(std430, binding = 1) readonly buffer Bias { float bias[]; };
layout(std430, binding = 2) buffer Y { float y[]; };  // [N, OUT, OH, OW]
layout(binding = 3) uniform samplerBuffer y_t;  // binding 2's tensor: the accumulating reads, one gather each
const uint HAS_BIAS = 1u, LEAKY = 4u, RELU = 8u;  // CONV_* of conv2d_push.glsl
void main() {
  const uint q = gl_GlobalInvocationID.x, o = gl_GlobalInvocationID.y;
  if (q >= pc.TQ) return;
  vec4 mv[AA];
  [[unroll]] for (uint xi = 0u; xi < AA; ++xi) mv[xi] = texelFetch(m_t, int((xi * pc.OUTP + o) * pc.TQ + q));
  const float b = (pc.flags & HAS_BIAS) != 0u ? bias[o] : 0.0;
  [[unroll]] for (uint j = 0u; j < 4u; ++j) {
    const uint t = q * 4u + j;
    if (t >= pc.T) continue;
    const uint per = pc.TH * pc.TW, n = t / per, ty = (t % per) / pc.TW, tx = t % pc.TW;
    float am[M * ALPHA];  // A^T m
    [[unroll]] for (uint a = 0u; a < M; ++a)
      [[unroll]] for (uint k = 0u; k < ALPHA; ++k) {
        float s = 0.0;
        [[unroll]] for (uint i = 0u; i < ALPHA; ++i) s += at(a, i) * mv[i * ALPHA + k][j];
        am[a * ALPHA + k] = s;
      }
    [[unroll]] for (uint a = 0u; a < M; ++a) {
      const uint oy = ty * M + a;
      if (oy >= pc.OH) continue;
      const uint row = ((n * pc.OUT + o) * pc.OH + oy) * pc.OW;
      [[unroll]] for (uint e = 0u; e < M; ++e) {
        const uint ox = tx * M + e;
        if (ox >= pc.OW) continue;
        float s = 0.0;
        [[unroll]] for (uint k = 0u; k < ALPHA; ++k) s += am[a * ALPHA + k] * at(e, k);
        float v = s + b;
        if (ACCUMULATE != 0u) v += texelFetch(y_t, int(row + ox)).x;
        if ((pc.flags & RELU) != 0u) v = max(v, 0.0);
        else if ((pc.flags & LEAKY) != 0u) v = v > 0.0 ? v : pc.slope * v;
        y[row + ox] = v;
      }
    }
  }
}
