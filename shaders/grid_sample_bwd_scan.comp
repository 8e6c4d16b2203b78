#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Image gradient of grid_sample / flow_warp as a gather, pass 2: exclusive prefix sum of the
// list counts (pc.count of them, the last one 0, so it becomes the total) into list starts,
// in three dispatches: PHASE 0: sums of chunks of SCAN_CHUNK counts; PHASE 1: one invocation
// scans the pc.bx chunk sums; PHASE 2: every chunk rescans its counts from its chunk start.
#include "epc.glsl"
#include "sample.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const uint PHASE = 0u;
const uint SCAN_CHUNK = 64u;  // kScanChunk in engine/ops/warp.cpp
layout(std430, binding = 0) buffer Cnt { uint cnt[]; };
layout(std430, binding = 1) buffer Sums { uint sums[]; };

void main() {
  const uint i = flat_invocation(EPC_LOCAL);
  if (PHASE == 1u) {
    if (i != 0u) return;
    uint run = 0u;
    for (uint j = 0u; j < pc.bx; ++j) {
      const uint v = sums[j];
      sums[j] = run;
      run += v;
    }
    return;
  }
  if (i >= pc.bx) return;
  const uint b = SCAN_CHUNK * i, e = min(b + SCAN_CHUNK, pc.count);
  if (PHASE == 0u) {
    uint s = 0u;
    for (uint j = b; j < e; ++j) s += cnt[j];
    sums[i] = s;
  } else {
    uint run = sums[i];
    for (uint j = b; j < e; ++j) {
      const uint v = cnt[j];
      cnt[j] = run;
      run += v;
    }
  }
}
