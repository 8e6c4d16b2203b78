#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Image gradient of grid_sample / flow_warp, pass 2 of 3: every output pixel adds dy * w to
// its four taps. A scatter, made deterministic with fixed point: with M = max |dy| (pass 1)
// and e = min(29 - floor(log2 M), 126), each contribution q = round(dy * w * 2^e) is an integer with
// |q| <= 2^30, and it is added exactly into a 64-bit two's complement accumulator per image
// element (low word, then the high word with the carry out of the low one). Integer addition
// is associative, so the sums are the same bits whatever order the atomics land in.
// Precision: |rounding| <= 0.5 * 2^-e <= M * 2^-30 per contribution.
#include "epc.glsl"
#include "sample.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const bool FLOW = false;
// PIX1: one output pixel per invocation (tiled and generic variants: coalesced coordinate and
// dy loads on GPUs), else runs of 4 (lanes8). The sums do not depend on it.
layout(constant_id = 1) const bool PIX1 = false;
const uint R = PIX1 ? 1u : 4u;
layout(std430, binding = 0) readonly buffer Crd { float crd[]; };
layout(std430, binding = 1) readonly buffer DY { float dy[]; };
layout(std430, binding = 2) buffer Acc { uint acc[]; };

void add64(uint i, int q) {
  if (q == 0) return;
  const uint lo = uint(q);
  const uint old = atomicAdd(acc[2u * i], lo);
  const uint hi = (q < 0 ? 0xffffffffu : 0u) + (old + lo < old ? 1u : 0u);
  if (hi != 0u) atomicAdd(acc[2u * i + 1u], hi);
}

void main() {
  const uint bits = acc[pc.hdr];
  if (bits == 0u || bits >= 0x7f800000u) return;  // all-zero dy, or non-finite (pass 3 writes NaN)
  const int e = min(29 - (int(bits >> 23u) - 127), 126);  // as the gather (2^e a float there)
  const uint t = flat_invocation(EPC_LOCAL);
  if (t >= pc.N * pc.runs) return;
  const uint n = t / pc.runs, p0 = (t % pc.runs) * R;
  const uint P = pc.Ho * pc.Wo;
  Taps tp[4];
  [[unroll]] for (uint k = 0u; k < R; ++k) {
    const uint p = min(p0 + k, P - 1u);
    float x = crd[n * 2u * P + p], y = crd[n * 2u * P + P + p];
    if (FLOW) {
      x += float(p % pc.Wo);
      y += float(p / pc.Wo);
    }
    tp[k] = bilinear_taps(x, y);
    if (p0 + k >= P) tp[k].m00 = tp[k].m01 = tp[k].m10 = tp[k].m11 = false;
  }
  const uint hw = pc.H * pc.W;
  uint ib = n * pc.C * hw, ob = n * pc.C * P + p0;
  for (uint c = 0u; c < pc.C; ++c, ib += hw, ob += P) {
    [[unroll]] for (uint k = 0u; k < R; ++k) {
      const Taps q = tp[k];
      if (!(q.m00 || q.m01 || q.m10 || q.m11)) continue;
      const float d = dy[ob + k];
      const float gx = 1.0 - q.fx, gy = 1.0 - q.fy;
      if (q.m00) add64(ib + q.o00, int(roundEven(ldexp(d * (gx * gy), e))));
      if (q.m01) add64(ib + q.o01, int(roundEven(ldexp(d * (q.fx * gy), e))));
      if (q.m10) add64(ib + q.o10, int(roundEven(ldexp(d * (gx * q.fy), e))));
      if (q.m11) add64(ib + q.o11, int(roundEven(ldexp(d * (q.fx * q.fy), e))));
    }
  }
}
