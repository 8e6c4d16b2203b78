#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Micro-benchmark of the load paths the warp and correlation kernels can use on lavapipe
// (apps/bench/flow_ops_bench.cpp, "probe/..."; MODE 1 and 6 also serve the engine's texel
// binding tests, tests/engine/test_recorder.cpp): each invocation owns 16 consecutive floats
// (as the element-wise kernels do) and writes them as 4 vec4s to a storage buffer.
//   MODE 0: copy, vec4 storage-buffer loads         MODE 1: copy, RGBA32F texel fetches
//   MODE 2: 4 taps per float at lane-varying offsets, storage-buffer float loads
//   MODE 3: the same taps as R32F texel fetches
//   MODE 4: MODE 2 with the taps' bounds masks (as the warp's zero padding)
//   MODE 5: MODE 3 with the same masks
//   MODE 6: copy, RGBA32F texel fetches, imageStore to an RGBA32F storage texel buffer
//   MODE 7: store only (no loads), storage buffer   MODE 8: store only, imageStore
//   MODE 9: FMA peak: 16 register accumulators, 256 iterations of 16 FMAs each, no loads
#include "epc.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const uint MODE = 0u;
layout(push_constant) uniform P { uint n; } pc;  // floats (multiple of 16)
layout(std430, binding = 0) readonly buffer In { float x[]; };
layout(std430, binding = 0) readonly buffer In4 { vec4 x4[]; };
layout(binding = 1) uniform samplerBuffer t1;
layout(binding = 2) uniform samplerBuffer t4;
layout(std430, binding = 3) writeonly buffer Out4 { vec4 o4[]; };
layout(rgba32f, binding = 4) uniform writeonly imageBuffer im4;

void main() {
  const uint b = ew_begin();
  if (b >= pc.n) return;
  if (MODE == 9u) {
    float acc[16];
    [[unroll]] for (uint i = 0u; i < 16u; ++i) acc[i] = float(b + i);
    const float m = 0.999 + 1e-9 * float(b), a = 1e-3;
    for (uint it = 0u; it < 256u; ++it)
      [[unroll]] for (uint i = 0u; i < 16u; ++i) acc[i] = fma(acc[i], m, a);
    [[unroll]] for (uint q = 0u; q < 4u; ++q) o4[(b + 4u * q) / 4u] = vec4(acc[4u * q], acc[4u * q + 1u], acc[4u * q + 2u], acc[4u * q + 3u]);
    return;
  }
  [[unroll]] for (uint q = 0u; q < 4u; ++q) {
    const uint i0 = b + 4u * q;
    vec4 v;
    if (MODE == 0u) {
      v = x4[i0 / 4u];
    } else if (MODE == 1u || MODE == 6u) {
      v = texelFetch(t4, int(i0 / 4u));
    } else if (MODE >= 7u) {
      v = vec4(float(i0), 1.0, 2.0, 3.0);
    } else {
      [[unroll]] for (uint e = 0u; e < 4u; ++e) {
        const uint i = i0 + e;
        const uint h = (i * 2654435761u) >> 28;  // 0..15, differs per lane
        const int j0 = int(i), j1 = int(i) + int(h) - 8, j2 = j1 + 416, j3 = j2 + 1;
        const bool m1 = j1 >= 0, m3 = j3 < int(pc.n), m2 = j2 < int(pc.n);
        const uint c1 = m1 ? uint(j1) : 0u, c2 = m2 ? uint(j2) : 0u, c3 = m3 ? uint(j3) : 0u;
        float a0, a1, a2, a3;
        if (MODE == 2u || MODE == 4u) {
          a0 = x[j0]; a1 = x[c1]; a2 = x[c2]; a3 = x[c3];
        } else {
          a0 = texelFetch(t1, j0).x; a1 = texelFetch(t1, int(c1)).x; a2 = texelFetch(t1, int(c2)).x;
          a3 = texelFetch(t1, int(c3)).x;
        }
        if (MODE >= 4u) {
          a1 = m1 ? a1 : 0.0; a2 = m2 ? a2 : 0.0; a3 = m3 ? a3 : 0.0;
        }
        v[e] = 0.25 * a0 + 0.5 * a1 + 0.125 * a2 + 0.0625 * a3;
      }
    }
    if (MODE == 6u || MODE == 8u)
      imageStore(im4, int(i0 / 4u), v);
    else
      o4[i0 / 4u] = v;
  }
}
