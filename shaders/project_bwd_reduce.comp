#version 450
#extension GL_GOOGLE_include_directive : require
// Sums the [N, P, 12] partial transform gradients of project_bwd / rigid_flow_bwd in a fixed
// order: output row q of batch element b is the sequential sum of partial rows
// q*SEG .. q*SEG+SEG-1. Intermediate levels write [N, Q, 12]; the final level (Q = 1) writes
// dT [N,4,4] (=, or += when accumulate), rows 0..2 from the 12 sums, row 3 zero.
// Invocation (b, q, k) with k fastest, so that neighbouring lanes read neighbouring floats.
#include "epc.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(std430, binding = 0) readonly buffer I { float x[]; };
layout(std430, binding = 1) buffer O { float y[]; };
layout(push_constant) uniform Push { uint n, parts, outs, seg, final_level, accumulate; } p;
void main() {
  const uint inv = flat_invocation(EPC_LOCAL);
  const uint kout = p.final_level != 0u ? 16u : 12u;
  const uint k = inv % kout, rest = inv / kout;
  const uint q = rest % p.outs, b = rest / p.outs;
  if (b >= p.n) return;
  float s = 0.0;
  if (k < 12u) {
    const uint j0 = q * p.seg, j1 = min(j0 + p.seg, p.parts);
    for (uint j = j0; j < j1; ++j) s += x[(b * p.parts + j) * 12u + k];
  }
  const uint oi = (b * p.outs + q) * kout + k;
  y[oi] = p.accumulate != 0u ? y[oi] + s : s;
}
