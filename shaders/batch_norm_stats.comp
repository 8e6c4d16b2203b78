#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
// Pass 1 of the batch statistics: (count, mean, M2) of each chunk, two loops over the chunk
// (mean first, then squared deviations) for accuracy.
#include "epc.glsl"
#include "batch_norm.glsl"
#include "tensor_io.glsl"
layout(local_size_x = EPC_LOCAL) in;
EPC_INPUT(0, x)
layout(std430, binding = 1) writeonly buffer Part { float part[]; };  // [C][N][Q][3]
void main() {
  uint j = flat_invocation(EPC_LOCAL);
  if (j >= pc.C * pc.N * pc.Q) return;
  uint q = j % pc.Q, n = (j / pc.Q) % pc.N, c = j / (pc.Q * pc.N);
  uint begin = q * pc.L, end = min(begin + pc.L, pc.HW);
  uint base = (n * pc.C + c) * pc.HW;
  // Both loops in index order, through aligned vec4 loads between a scalar head and tail
  // (a lane-varying load is a per-lane loop on lavapipe: one per 4 values instead of per value).
  const uint a = bn_aligned(base, begin, end);
  float s = 0.0;
  uint i = begin;
  for (; i < a; ++i) s += READ(x, base + i);
  for (; i + 4u <= end; i += 4u) {
    const vec4 v = READ4(x, (base + i) / 4u);
    s += v.x; s += v.y; s += v.z; s += v.w;
  }
  for (; i < end; ++i) s += READ(x, base + i);
  float cnt = float(end > begin ? end - begin : 0u);
  float mean = cnt > 0.0 ? s / cnt : 0.0;
  float m2 = 0.0;
  for (i = begin; i < a; ++i) m2 += (READ(x, base + i) - mean) * (READ(x, base + i) - mean);
  for (; i + 4u <= end; i += 4u) {
    const vec4 d = READ4(x, (base + i) / 4u) - mean;
    m2 += d.x * d.x; m2 += d.y * d.y; m2 += d.z * d.z; m2 += d.w * d.w;
  }
  for (; i < end; ++i) m2 += (READ(x, base + i) - mean) * (READ(x, base + i) - mean);
  part[3u * j] = cnt;
  part[3u * j + 1u] = mean;
  part[3u * j + 2u] = m2;
}
