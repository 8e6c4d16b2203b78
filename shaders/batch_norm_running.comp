#version 450
#extension GL_GOOGLE_include_directive : require
// Inference: (mean, 1/sqrt(var + eps)) from the running averages, which stay read-only (a
// shader of its own, so that nothing here can write the parameters; batch_norm_finalize.comp
// computes and updates them in training).
#include "epc.glsl"
#include "batch_norm.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(std430, binding = 0) readonly buffer RunMean { float run_mean[]; };
layout(std430, binding = 1) readonly buffer RunVar { float run_var[]; };
layout(std430, binding = 2) writeonly buffer Stats { float stats[]; };  // [C][2]
void main() {
  uint c = flat_invocation(EPC_LOCAL);
  if (c >= pc.C) return;
  stats[2u * c] = run_mean[c];
  stats[2u * c + 1u] = inversesqrt(run_var[c] + pc.eps);
}
