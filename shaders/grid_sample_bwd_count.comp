#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Image gradient of grid_sample / flow_warp as a gather (see grid_sample_bwd_gather.comp),
// pass 1: the inverse tap lists are counted. Every output pixel t (flat over N * Ho * Wo)
// and tap k with a non-zero weight inside the image takes a slot in the list of that image
// pixel: rank[4 t + k] = atomicAdd(count[image pixel], 1). The slot order is not
// deterministic, but the gather sums in 64-bit fixed point, where order does not matter.
// FILL = true (pass 3, after the counts became list starts): the entry (t's plane index,
// weight bits) goes to ent[start[image pixel] + rank[4 t + k]].
#include "epc.glsl"
#include "sample.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const bool FLOW = false;
layout(constant_id = 1) const bool FILL = false;
layout(std430, binding = 0) readonly buffer Crd { float crd[]; };
layout(std430, binding = 1) buffer Cnt { uint cnt[]; };     // counts (FILL: list starts)
layout(std430, binding = 2) buffer Rank { uint rank[]; };
layout(std430, binding = 3) writeonly buffer Ent { uvec2 ent[]; };

void main() {
  const uint t = flat_invocation(EPC_LOCAL);
  const uint P = pc.Ho * pc.Wo;
  if (t >= pc.N * P) return;
  const uint n = t / P, p = t % P;
  float x = crd[n * 2u * P + p], y = crd[n * 2u * P + P + p];
  if (FLOW) {
    x += float(p % pc.Wo);
    y += float(p / pc.Wo);
  }
  const Taps q = bilinear_taps(x, y);
  const float gx = 1.0 - q.fx, gy = 1.0 - q.fy;
  // Same weight expressions as the forward and the scatter path.
  const float w[4] = float[4](gx * gy, q.fx * gy, gx * q.fy, q.fx * q.fy);
  const bool m[4] = bool[4](q.m00, q.m01, q.m10, q.m11);
  const uint o[4] = uint[4](q.o00, q.o01, q.o10, q.o11);
  const uint ib = n * pc.H * pc.W;
  [[unroll]] for (uint k = 0u; k < 4u; ++k) {
    if (!m[k] || w[k] == 0.0) continue;
    if (FILL) {
      ent[cnt[ib + o[k]] + rank[4u * t + k]] = uvec2(p, floatBitsToUint(w[k]));
    } else {
      rank[4u * t + k] = atomicAdd(cnt[ib + o[k]], 1u);
    }
  }
}
