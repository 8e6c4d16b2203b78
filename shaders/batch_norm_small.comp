#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#extension GL_KHR_shader_subgroup_arithmetic : require
// variant: texel
// Batch norm in training for channels of few values (lanes8 devices): one workgroup of one
// 8-lane subgroup per channel does what batch_norm_stats, batch_norm_finalize and batch_norm
// do in three dispatches: the batch mean (subgroupAdd of the lanes' sums), the biased variance
// (a second pass over the squared deviations), the statistics and running averages (lane 0),
// and the normalised output. On lavapipe every dispatch costs about 24 us of thread wake-ups,
// more than these channels' work (docs/kernels.md, "Batch norm of small channels").
#include "epc.glsl"
#include "batch_norm.glsl"
#include "tensor_io.glsl"
layout(local_size_x = 8) in;
layout(constant_id = 0) const bool RELU = false;
EPC_INPUT(0, x)
layout(std430, binding = 1) buffer RunMean { float run_mean[]; };
layout(std430, binding = 2) buffer RunVar { float run_var[]; };
layout(std430, binding = 3) writeonly buffer Stats { float stats[]; };  // [C][2]
layout(std430, binding = 4) readonly buffer Gamma { float gamma[]; };
layout(std430, binding = 5) readonly buffer Beta { float beta[]; };
layout(std430, binding = 6) writeonly buffer Y { float y[]; };
layout(std430, binding = 6) writeonly buffer Y4 { vec4 y4[]; };
float bn_act(float v) { return RELU ? max(v, 0.0) : v; }
vec4 bn_act(vec4 v) { return RELU ? max(v, vec4(0.0)) : v; }
void main() {
  const uint c = gl_WorkGroupID.x, lane = gl_SubgroupInvocationID;
  const bool vec = pc.HW % 4u == 0u;  // every plane starts 16-byte aligned
  const uint hw4 = pc.HW / 4u;
  // Sums as plain chains marked precise, so that no pipeline's compiler reorders them: the
  // fused relu and the plain kernel must round alike.
  precise float s = 0.0;
  for (uint n = 0u; n < pc.N; ++n) {
    const uint base = (n * pc.C + c) * pc.HW;
    if (vec) {
      for (uint v = lane; v < hw4; v += 8u) {
        const vec4 t = READ4(x, base / 4u + v);
        s += t.x; s += t.y; s += t.z; s += t.w;
      }
    } else {
      for (uint p = lane; p < pc.HW; p += 8u) s += READ(x, base + p);
    }
  }
  const float cnt = float(pc.N * pc.HW);
  const float mean = subgroupAdd(s) / cnt;
  precise float q = 0.0;
  for (uint n = 0u; n < pc.N; ++n) {
    const uint base = (n * pc.C + c) * pc.HW;
    if (vec) {
      for (uint v = lane; v < hw4; v += 8u) {
        const vec4 d = READ4(x, base / 4u + v) - mean;
        q += d.x * d.x; q += d.y * d.y; q += d.z * d.z; q += d.w * d.w;
      }
    } else {
      for (uint p = lane; p < pc.HW; p += 8u) {
        const float d = READ(x, base + p) - mean;
        q += d * d;
      }
    }
  }
  const float m2 = subgroupAdd(q);
  const float var = m2 / cnt, invstd = inversesqrt(var + pc.eps);
  if (lane == 0u) {
    stats[2u * c] = mean;
    stats[2u * c + 1u] = invstd;
    const float unbiased = cnt > 1.0 ? m2 / (cnt - 1.0) : var;
    run_mean[c] = (1.0 - pc.momentum) * run_mean[c] + pc.momentum * mean;
    run_var[c] = (1.0 - pc.momentum) * run_var[c] + pc.momentum * unbiased;
  }
  // batch_norm.comp's arithmetic per value.
  const float scale = invstd * gamma[c];
  const float shift = beta[c] - mean * scale;
  for (uint n = 0u; n < pc.N; ++n) {
    const uint base = (n * pc.C + c) * pc.HW;
    if (vec) {
      for (uint v = lane; v < hw4; v += 8u) y4[base / 4u + v] = bn_act(READ4(x, base / 4u + v) * scale + shift);
    } else {
      for (uint p = lane; p < pc.HW; p += 8u) y[base + p] = bn_act(READ(x, base + p) * scale + shift);
    }
  }
}
