#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Winograd weight gradient's last pass: dw[o][in] (=, +=) G^T P G, P[xi] the product summed over
// its S splits in order (conv2d_winograd_wgrad_gemm.comp). The gradient of the forward's
// Y = A^T [(G g G^T) . (B^T d B)] A with respect to g is G^T [(A dY A^T) . (B^T d B)] G.
#include "epc.glsl"
#include "winograd.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(push_constant) uniform WgradOutPush { uint count, S, accumulate; } pc;  // count = OUT * IN
layout(binding = 0) uniform samplerBuffer p_t;  // [S, AA, OUT, IN]
layout(std430, binding = 1) buffer DW { float dw[]; };  // [OUT, IN, 3, 3]
void main() {
  const uint k = flat_invocation(EPC_LOCAL);
  if (k >= pc.count) return;
  float pm[AA];
  [[unroll]] for (uint xi = 0u; xi < AA; ++xi) {
    float s = 0.0;
    for (uint sp = 0u; sp < pc.S; ++sp) s += texelFetch(p_t, int((sp * AA + xi) * pc.count + k)).x;
    pm[xi] = s;
  }
  float pg[ALPHA * 3u];  // P G
  [[unroll]] for (uint a = 0u; a < ALPHA; ++a)
    [[unroll]] for (uint c = 0u; c < 3u; ++c) {
      float s = 0.0;
      [[unroll]] for (uint b = 0u; b < ALPHA; ++b) s += pm[a * ALPHA + b] * gm(b, c);
      pg[a * 3u + c] = s;
    }
  [[unroll]] for (uint r = 0u; r < 3u; ++r)
    [[unroll]] for (uint c = 0u; c < 3u; ++c) {
      float s = 0.0;
      [[unroll]] for (uint a = 0u; a < ALPHA; ++a) s += gm(a, r) * pg[a * 3u + c];
      const uint i = k * 9u + r * 3u + c;
      dw[i] = pc.accumulate != 0u ? dw[i] + s : s;
    }
}
