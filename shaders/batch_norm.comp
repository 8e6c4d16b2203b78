#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// variant: texel
// y = (x - mean[c]) * invstd[c] * gamma[c] + beta[c]. Grid (chunks of the plane, C, N): each
// invocation owns 16 consecutive values of one (n, c) plane, so no index division.
#include "epc.glsl"
#include "batch_norm.glsl"
#include "tensor_io.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const bool RELU = false;  // y = relu(...), as unary_ops' max(x, 0)
EPC_INPUT(0, x)
layout(std430, binding = 1) readonly buffer Stats { float stats[]; };
layout(std430, binding = 2) readonly buffer Gamma { float gamma[]; };
layout(std430, binding = 3) readonly buffer Beta { float beta[]; };
layout(std430, binding = 4) writeonly buffer Y { float y[]; };
layout(std430, binding = 4) writeonly buffer Y4 { vec4 y4[]; };
float bn_act(float v) { return RELU ? max(v, 0.0) : v; }
vec4 bn_act(vec4 v) { return RELU ? max(v, vec4(0.0)) : v; }
void main() {
  uint c = gl_WorkGroupID.y, n = gl_WorkGroupID.z;
  uint begin = (gl_WorkGroupID.x * EPC_LOCAL + gl_LocalInvocationID.x) * EW_CHUNK;
  if (begin >= pc.HW) return;
  float scale = stats[2u * c + 1u] * gamma[c];
  float shift = beta[c] - stats[2u * c] * scale;
  uint base = (n * pc.C + c) * pc.HW;
  if (base % 4u == 0u && begin + EW_CHUNK <= pc.HW) {  // whole aligned chunk: vec4 loads and stores
    [[unroll]] for (uint k = 0u; k < EW_CHUNK / 4u; ++k)
      y4[(base + begin) / 4u + k] = bn_act(READ4(x, (base + begin) / 4u + k) * scale + shift);
    return;
  }
  for (uint i = begin; i < min(begin + EW_CHUNK, pc.HW); ++i) y[base + i] = bn_act(READ(x, base + i) * scale + shift);
}
