#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// variant: texel
// Backward pass 3: dx = gamma * invstd * (dy - mean(dy) - xhat * mean(dy * xhat)) with batch
// statistics (TRAINING), or gamma * invstd * dy with running statistics (constants).
#include "epc.glsl"
#include "batch_norm.glsl"
#include "tensor_io.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const bool TRAINING = true;
EPC_INPUT(0, x)
EPC_INPUT(1, dy)
layout(std430, binding = 2) readonly buffer Stats { float stats[]; };
layout(std430, binding = 3) readonly buffer Gamma { float gamma[]; };
layout(std430, binding = 4) readonly buffer Coef { float coef[]; };
layout(std430, binding = 5) buffer DX { float dx[]; };
layout(std430, binding = 5) buffer DX4 { vec4 dx4[]; };
EPC_INPUT(6, y)  // the fused relu's output (RELU)
layout(constant_id = 1) const bool RELU = false;
void main() {
  uint c = gl_WorkGroupID.y, n = gl_WorkGroupID.z;
  uint begin = (gl_WorkGroupID.x * EPC_LOCAL + gl_LocalInvocationID.x) * EW_CHUNK;
  if (begin >= pc.HW) return;
  float mean = stats[2u * c], invstd = stats[2u * c + 1u];
  float k = gamma[c] * invstd;
  float m_dy = TRAINING ? coef[2u * c] : 0.0, m_dyx = TRAINING ? coef[2u * c + 1u] : 0.0;
  uint base = (n * pc.C + c) * pc.HW;
  if (base % 4u == 0u && begin + EW_CHUNK <= pc.HW) {  // whole aligned chunk: vec4 loads and stores
    [[unroll]] for (uint q = 0u; q < EW_CHUNK / 4u; ++q) {
      const uint v = (base + begin) / 4u + q;
      const vec4 xhat = (READ4(x, v) - mean) * invstd;
      const vec4 g = k * ((RELU ? relu_mask(READ4(dy, v), READ4(y, v)) : READ4(dy, v)) - m_dy - xhat * m_dyx);
      dx4[v] = (pc.flags & 1u) != 0u ? dx4[v] + g : g;
    }
    return;
  }
  for (uint i = begin; i < min(begin + EW_CHUNK, pc.HW); ++i) {
    float xhat = (READ(x, base + i) - mean) * invstd;
    float g = k * ((RELU ? relu_mask(READ(dy, base + i), READ(y, base + i)) : READ(dy, base + i)) - m_dy - xhat * m_dyx);
    dx[base + i] = (pc.flags & 1u) != 0u ? dx[base + i] + g : g;
  }
}
