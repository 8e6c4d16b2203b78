#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#extension GL_KHR_shader_subgroup_arithmetic : require
// variant: texel
// The backward of batch_norm_small.comp (training): one 8-lane workgroup per channel does what
// batch_norm_bwd_reduce, batch_norm_bwd_params and batch_norm_bwd_data do in three dispatches:
// dbeta = sum(dy), dgamma = sum(dy * xhat) (subgroupAdd of the lanes' sums; lane 0 writes
// them), then dx = gamma * invstd * (dy - mean(dy) - xhat * mean(dy * xhat)) where flags bit
// 3 asks for it. The fused relu's dy is masked with its output y, as there.
#include "epc.glsl"
#include "batch_norm.glsl"
#include "tensor_io.glsl"
layout(local_size_x = 8) in;
layout(constant_id = 0) const bool RELU = false;
EPC_INPUT(0, x)
EPC_INPUT(1, dy)
layout(std430, binding = 2) readonly buffer Stats { float stats[]; };
layout(std430, binding = 3) readonly buffer Gamma { float gamma[]; };
layout(std430, binding = 4) buffer DGamma { float dgamma[]; };
layout(std430, binding = 5) buffer DBeta { float dbeta[]; };
layout(std430, binding = 6) buffer DX { float dx[]; };
layout(std430, binding = 6) buffer DX4 { vec4 dx4[]; };
EPC_INPUT(7, y)  // the fused relu's output (RELU)
float grad(uint i) { return RELU ? relu_mask(READ(dy, i), READ(y, i)) : READ(dy, i); }
vec4 grad4(uint v) { return RELU ? relu_mask(READ4(dy, v), READ4(y, v)) : READ4(dy, v); }
void main() {
  const uint c = gl_WorkGroupID.x, lane = gl_SubgroupInvocationID;
  const bool vec = pc.HW % 4u == 0u;
  const uint hw4 = pc.HW / 4u;
  const float mean = stats[2u * c], invstd = stats[2u * c + 1u];
  // Plain chains marked precise (see batch_norm_small.comp).
  precise float s = 0.0, sx = 0.0;
  for (uint n = 0u; n < pc.N; ++n) {
    const uint base = (n * pc.C + c) * pc.HW;
    if (vec) {
      for (uint v = lane; v < hw4; v += 8u) {
        const vec4 g = grad4(base / 4u + v), xhat = (READ4(x, base / 4u + v) - mean) * invstd;
        s += g.x; sx += g.x * xhat.x;
        s += g.y; sx += g.y * xhat.y;
        s += g.z; sx += g.z * xhat.z;
        s += g.w; sx += g.w * xhat.w;
      }
    } else {
      for (uint p = lane; p < pc.HW; p += 8u) {
        const float g = grad(base + p);
        s += g;
        sx += g * ((READ(x, base + p) - mean) * invstd);
      }
    }
  }
  const float S = subgroupAdd(s), SX = subgroupAdd(sx);
  if (lane == 0u) {
    dgamma[c] = (pc.flags & 2u) != 0u ? dgamma[c] + SX : SX;
    dbeta[c] = (pc.flags & 4u) != 0u ? dbeta[c] + S : S;
  }
  if ((pc.flags & 8u) == 0u) return;
  const float m = float(pc.N * pc.HW);
  const float m_dy = S / m, m_dyx = SX / m, k = gamma[c] * invstd;
  for (uint n = 0u; n < pc.N; ++n) {
    const uint base = (n * pc.C + c) * pc.HW;
    if (vec) {
      for (uint v = lane; v < hw4; v += 8u) {
        const uint i4 = base / 4u + v;
        const vec4 xhat = (READ4(x, i4) - mean) * invstd;
        const vec4 g = k * (grad4(i4) - m_dy - xhat * m_dyx);
        dx4[i4] = (pc.flags & 1u) != 0u ? dx4[i4] + g : g;
      }
    } else {
      for (uint p = lane; p < pc.HW; p += 8u) {
        const float xhat = (READ(x, base + p) - mean) * invstd;
        const float g = k * (grad(base + p) - m_dy - xhat * m_dyx);
        dx[base + p] = (pc.flags & 1u) != 0u ? dx[base + p] + g : g;
      }
    }
  }
}
