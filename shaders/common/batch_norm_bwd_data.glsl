// The body of batch_norm_bwd_data.comp and batch_norm_bwd_data_texel.comp (see there); the
// including shader declares x, dy and y (RELU) as LX1/LDY1/LY1(i) and LX4/LDY4/LY4(i).
#include "epc.glsl"
#include "batch_norm.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const bool TRAINING = true;
layout(std430, binding = 2) readonly buffer Stats { float stats[]; };
layout(std430, binding = 3) readonly buffer Gamma { float gamma[]; };
layout(std430, binding = 4) readonly buffer Coef { float coef[]; };
layout(std430, binding = 5) buffer DX { float dx[]; };
layout(std430, binding = 5) buffer DX4 { vec4 dx4[]; };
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
      const vec4 xhat = (LX4(v) - mean) * invstd;
      const vec4 g = k * ((RELU ? relu_mask(LDY4(v), LY4(v)) : LDY4(v)) - m_dy - xhat * m_dyx);
      dx4[v] = (pc.flags & 1u) != 0u ? dx4[v] + g : g;
    }
    return;
  }
  for (uint i = begin; i < min(begin + EW_CHUNK, pc.HW); ++i) {
    float xhat = (LX1(base + i) - mean) * invstd;
    float g = k * ((RELU ? relu_mask(LDY1(base + i), LY1(base + i)) : LDY1(base + i)) - m_dy - xhat * m_dyx);
    dx[base + i] = (pc.flags & 1u) != 0u ? dx[base + i] + g : g;
  }
}
