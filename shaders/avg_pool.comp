#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// avg_pool2d forward: each invocation computes a run of 4 consecutive outputs of one row,
// loading each input of the run's combined window once and adding it to the outputs whose
// window holds it (3x3 stride 1: 6 loads per row for 4 outputs instead of 12).
#include "epc.glsl"
#include "pool.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const bool VEC4 = false;  // OW % 4 == 0
layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 1) writeonly buffer Y { float y[]; };
layout(std430, binding = 1) writeonly buffer Y4 { vec4 y4[]; };

void main() {
  const uint t = flat_invocation(EPC_LOCAL);
  const uint run = t % pc.runs;
  const uint row = t / pc.runs;  // plane * OH + oy
  if (row >= pc.planes * pc.OH) return;
  const uint plane = row / pc.OH, oy = row % pc.OH;
  int y0, y1;
  pool_window(oy, pc.H, y0, y1);
  int ws[4];
  [[unroll]] for (uint j = 0u; j < 4u; ++j) ws[j] = int(min(run * 4u + j, pc.OW - 1u)) * pc.s - pc.p;
  const int c0 = max(ws[0], 0), c1 = min(ws[3] + pc.k, int(pc.W));
  vec4 acc = vec4(0.0);
  for (int iy = y0; iy < y1; ++iy) {
    const uint rbase = (plane * pc.H + uint(iy)) * pc.W;
    for (int ix = c0; ix < c1; ++ix) {
      const float v = x[rbase + uint(ix)];
      [[unroll]] for (uint j = 0u; j < 4u; ++j)
        if (ix >= ws[j] && ix < ws[j] + pc.k) acc[j] += v;
    }
  }
  [[unroll]] for (uint j = 0u; j < 4u; ++j) acc[j] /= pool_count(oy, min(run * 4u + j, pc.OW - 1u));
  const uint ob = row * pc.OW + run * 4u;
  if (VEC4) {
    y4[ob / 4u] = acc;
  } else {
    [[unroll]] for (uint j = 0u; j < 4u; ++j)
      if (run * 4u + j < pc.OW) y[ob + j] = acc[j];
  }
}
