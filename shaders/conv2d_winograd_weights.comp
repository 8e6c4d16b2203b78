#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Winograd weight transform: V[xi][in][o] = (G g G^T)[xi] of the 3x3 kernel g that maps input
// channel `in` to output channel o; o runs to OUTP (a multiple of the GEMM's channel block),
// zero past OUT. TRANSPOSED: the input gradient of a stride-1 conv2d, the conv of dy with the
// kernel turned by 180 degrees and the channel roles swapped (in = oc, o = c).
#include "epc.glsl"
#include "winograd.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 2) const uint TRANSPOSED = 0u;
layout(push_constant) uniform WeightsPush { uint IN, OUT, OUTP; } pc;
layout(std430, binding = 0) readonly buffer W { float w[]; };  // [OC, C, 3, 3]
layout(std430, binding = 1) writeonly buffer V { float v[]; };  // [AA, IN, OUTP]
void main() {
  const uint i = flat_invocation(EPC_LOCAL);
  if (i >= pc.IN * pc.OUTP) return;
  const uint in_c = i / pc.OUTP, o = i % pc.OUTP;
  float g[9];
  [[unroll]] for (uint k = 0u; k < 9u; ++k) {
    if (o >= pc.OUT) g[k] = 0.0;
    else if (TRANSPOSED == 0u) g[k] = w[(o * pc.IN + in_c) * 9u + k];
    else g[k] = w[(in_c * pc.OUT + o) * 9u + 8u - k];
  }
  float gg[ALPHA * 3u];  // G g
  [[unroll]] for (uint a = 0u; a < ALPHA; ++a)
    [[unroll]] for (uint k = 0u; k < 3u; ++k) {
      float s = 0.0;
      [[unroll]] for (uint j = 0u; j < 3u; ++j) s += gm(a, j) * g[j * 3u + k];
      gg[a * 3u + k] = s;
    }
  [[unroll]] for (uint a = 0u; a < ALPHA; ++a)
    [[unroll]] for (uint b = 0u; b < ALPHA; ++b) {
      float s = 0.0;
      [[unroll]] for (uint k = 0u; k < 3u; ++k) s += gg[a * 3u + k] * gm(b, k);
      v[((a * ALPHA + b) * pc.IN + in_c) * pc.OUTP + o] = s;
    }
}
