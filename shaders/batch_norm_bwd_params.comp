#version 450
#extension GL_GOOGLE_include_directive : require
// Backward pass 2: per channel, dbeta = sum(dy), dgamma = sum(dy * xhat) (fixed order), and
// the two means the data gradient needs.
#include "epc.glsl"
#include "batch_norm.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(std430, binding = 0) readonly buffer Part { float part[]; };
layout(std430, binding = 1) buffer DGamma { float dgamma[]; };
layout(std430, binding = 2) buffer DBeta { float dbeta[]; };
layout(std430, binding = 3) writeonly buffer Coef { float coef[]; };  // [C][2]: mean(dy), mean(dy*xhat)
void main() {
  uint c = flat_invocation(EPC_LOCAL);
  if (c >= pc.C) return;
  float s = 0.0, sx = 0.0;
  uint first = c * pc.N * pc.Q;
  for (uint k = 0u; k < pc.N * pc.Q; ++k) {
    s += part[2u * (first + k)];
    sx += part[2u * (first + k) + 1u];
  }
  dgamma[c] = (pc.flags & 2u) != 0u ? dgamma[c] + sx : sx;
  dbeta[c] = (pc.flags & 4u) != 0u ? dbeta[c] + s : s;
  float m = float(pc.N * pc.HW);
  coef[2u * c] = s / m;
  coef[2u * c + 1u] = sx / m;
}
