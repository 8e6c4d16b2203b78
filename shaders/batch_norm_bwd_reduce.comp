#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
// Backward pass 1: per chunk, sum(dy) and sum(dy * xhat) with xhat = (x - mean) * invstd.
#include "epc.glsl"
#include "batch_norm.glsl"
#include "tensor_io.glsl"
layout(local_size_x = EPC_LOCAL) in;
EPC_INPUT(0, x)
EPC_INPUT(1, dy)
layout(std430, binding = 2) readonly buffer Stats { float stats[]; };
layout(std430, binding = 3) writeonly buffer Part { float part[]; };  // [C][N][Q][2]
EPC_INPUT(4, y)  // the fused relu's output (RELU)
layout(constant_id = 0) const bool RELU = false;
float grad(uint i) { return RELU ? relu_mask(READ(dy, i), READ(y, i)) : READ(dy, i); }
void main() {
  uint j = flat_invocation(EPC_LOCAL);
  if (j >= pc.C * pc.N * pc.Q) return;
  uint q = j % pc.Q, n = (j / pc.Q) % pc.N, c = j / (pc.Q * pc.N);
  uint begin = q * pc.L, end = min(begin + pc.L, pc.HW);
  uint base = (n * pc.C + c) * pc.HW;
  float mean = stats[2u * c], invstd = stats[2u * c + 1u];
  // In index order, through aligned vec4 loads between a scalar head and tail (as the stats).
  const uint a = bn_aligned(base, begin, end);
  float s = 0.0, sx = 0.0;
  uint i = begin;
  for (; i < a; ++i) {
    s += grad(base + i);
    sx += grad(base + i) * (READ(x, base + i) - mean) * invstd;
  }
  for (; i + 4u <= end; i += 4u) {
    const uint v = (base + i) / 4u;
    const vec4 g = RELU ? relu_mask(READ4(dy, v), READ4(y, v)) : READ4(dy, v), xh = (READ4(x, v) - mean);
    s += g.x; sx += g.x * xh.x * invstd;
    s += g.y; sx += g.y * xh.y * invstd;
    s += g.z; sx += g.z * xh.z * invstd;
    s += g.w; sx += g.w * xh.w * invstd;
  }
  for (; i < end; ++i) {
    s += grad(base + i);
    sx += grad(base + i) * (READ(x, base + i) - mean) * invstd;
  }
  part[2u * j] = s;
  part[2u * j + 1u] = sx;
}
