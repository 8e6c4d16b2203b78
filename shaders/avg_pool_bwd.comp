#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// avg_pool2d backward as a gather: each invocation owns a run of 4 consecutive inputs of one
// row and sums dy / count over the outputs whose window holds them, output rows then columns
// in increasing order (fixed order, no atomics: the same bits on every run).
#include "epc.glsl"
#include "pool.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(std430, binding = 0) readonly buffer DY { float dy[]; };
layout(std430, binding = 1) buffer DX { float dx[]; };

void main() {
  const uint t = flat_invocation(EPC_LOCAL);
  const uint run = t % pc.runs;
  const uint row = t / pc.runs;  // plane * H + iy
  if (row >= pc.planes * pc.H) return;
  const uint plane = row / pc.H, iy = row % pc.H;
  int oy0, oy1;
  pool_outputs(iy, pc.OH, oy0, oy1);
  [[unroll]] for (uint j = 0u; j < 4u; ++j) {
    const uint ix = run * 4u + j;
    if (ix >= pc.W) break;
    int ox0, ox1;
    pool_outputs(ix, pc.OW, ox0, ox1);
    float g = 0.0;
    for (int oy = oy0; oy <= oy1; ++oy) {
      const uint obase = (plane * pc.OH + uint(oy)) * pc.OW;
      for (int ox = ox0; ox <= ox1; ++ox) g += dy[obase + uint(ox)] / pool_count(uint(oy), uint(ox));
    }
    const uint i = row * pc.W + ix;
    dx[i] = pc.accumulate != 0u ? dx[i] + g : g;
  }
}
