#version 450
#extension GL_GOOGLE_include_directive : require
// Backward pass 1: per chunk, sum(dy) and sum(dy * xhat) with xhat = (x - mean) * invstd.
#include "epc.glsl"
#include "batch_norm.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 0) readonly buffer X4 { vec4 x4[]; };
layout(std430, binding = 1) readonly buffer DY { float dy[]; };
layout(std430, binding = 1) readonly buffer DY4 { vec4 dy4[]; };
layout(std430, binding = 2) readonly buffer Stats { float stats[]; };
layout(std430, binding = 3) writeonly buffer Part { float part[]; };  // [C][N][Q][2]
layout(std430, binding = 4) readonly buffer Y { float y[]; };  // the fused relu's output (RELU)
layout(std430, binding = 4) readonly buffer Y4 { vec4 y4[]; };
layout(constant_id = 0) const bool RELU = false;
float grad(uint i) { return RELU ? relu_mask(dy[i], y[i]) : dy[i]; }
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
    sx += grad(base + i) * (x[base + i] - mean) * invstd;
  }
  for (; i + 4u <= end; i += 4u) {
    const uint v = (base + i) / 4u;
    const vec4 g = RELU ? relu_mask(dy4[v], y4[v]) : dy4[v], xh = (x4[v] - mean);
    s += g.x; sx += g.x * xh.x * invstd;
    s += g.y; sx += g.y * xh.y * invstd;
    s += g.z; sx += g.z * xh.z * invstd;
    s += g.w; sx += g.w * xh.w * invstd;
  }
  for (; i < end; ++i) {
    s += grad(base + i);
    sx += grad(base + i) * (x[base + i] - mean) * invstd;
  }
  part[2u * j] = s;
  part[2u * j + 1u] = sx;
}
