// The body of batch_norm_bwd_reduce.comp and batch_norm_bwd_reduce_texel.comp (see there); the
// including shader declares x, dy and y (RELU) as LX1/LDY1/LY1(i) (one float) and
// LX4/LDY4/LY4(i) (the aligned vec4 i).
#include "epc.glsl"
#include "batch_norm.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(std430, binding = 2) readonly buffer Stats { float stats[]; };
layout(std430, binding = 3) writeonly buffer Part { float part[]; };  // [C][N][Q][2]
layout(constant_id = 0) const bool RELU = false;
float grad(uint i) { return RELU ? relu_mask(LDY1(i), LY1(i)) : LDY1(i); }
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
    sx += grad(base + i) * (LX1(base + i) - mean) * invstd;
  }
  for (; i + 4u <= end; i += 4u) {
    const uint v = (base + i) / 4u;
    const vec4 g = RELU ? relu_mask(LDY4(v), LY4(v)) : LDY4(v), xh = (LX4(v) - mean);
    s += g.x; sx += g.x * xh.x * invstd;
    s += g.y; sx += g.y * xh.y * invstd;
    s += g.z; sx += g.z * xh.z * invstd;
    s += g.w; sx += g.w * xh.w * invstd;
  }
  for (; i < end; ++i) {
    s += grad(base + i);
    sx += grad(base + i) * (LX1(base + i) - mean) * invstd;
  }
  part[2u * j] = s;
  part[2u * j + 1u] = sx;
}
