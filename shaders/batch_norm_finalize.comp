#version 450
#extension GL_GOOGLE_include_directive : require
// Pass 2: merge the chunk partials of each channel in a fixed order (Chan et al.'s pairwise
// update), write (mean, 1/sqrt(var + eps)) with the biased variance used for normalising,
// and update the running averages with the unbiased variance (PyTorch's convention).
// (Inference reads the running averages: batch_norm_running.comp.)
#include "epc.glsl"
#include "batch_norm.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(std430, binding = 0) readonly buffer Part { float part[]; };
layout(std430, binding = 1) buffer RunMean { float run_mean[]; };
layout(std430, binding = 2) buffer RunVar { float run_var[]; };
layout(std430, binding = 3) writeonly buffer Stats { float stats[]; };  // [C][2]
void main() {
  uint c = flat_invocation(EPC_LOCAL);
  if (c >= pc.C) return;
  float cnt = 0.0, mean = 0.0, m2 = 0.0;
  uint first = c * pc.N * pc.Q;
  for (uint k = 0u; k < pc.N * pc.Q; ++k) {
    uint j = first + k;
    float nb = part[3u * j];
    if (nb == 0.0) continue;
    float mb = part[3u * j + 1u], m2b = part[3u * j + 2u];
    float total = cnt + nb;
    float delta = mb - mean;
    mean += delta * (nb / total);
    m2 += m2b + delta * delta * (cnt * nb / total);
    cnt = total;
  }
  float var = m2 / cnt;
  stats[2u * c] = mean;
  stats[2u * c + 1u] = inversesqrt(var + pc.eps);
  float unbiased = cnt > 1.0 ? m2 / (cnt - 1.0) : var;
  run_mean[c] = (1.0 - pc.momentum) * run_mean[c] + pc.momentum * mean;
  run_var[c] = (1.0 - pc.momentum) * run_var[c] + pc.momentum * unbiased;
}
