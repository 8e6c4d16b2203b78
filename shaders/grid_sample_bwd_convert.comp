#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// Image gradient of grid_sample / flow_warp, pass 3 of 3: the 64-bit fixed-point sums back to
// float (sign and magnitude, one rounding: relative error < 2^-23), scaled by 2^-e; written
// into the gradient or added to it. If any dy was non-finite the whole gradient is NaN.
#include "epc.glsl"
#include "sample.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(std430, binding = 0) readonly buffer Acc { uint acc[]; };
layout(std430, binding = 1) buffer DX { float dx[]; };

void main() {
  const uint i = flat_invocation(EPC_LOCAL);
  if (i >= pc.count) return;
  const uint bits = acc[pc.hdr];
  float v = 0.0;
  if (bits >= 0x7f800000u) {
    v = uintBitsToFloat(0x7fc00000u);
  } else if (bits != 0u) {
    const int e = min(29 - (int(bits >> 23u) - 127), 126);  // grid_sample_bwd_image.comp
    uint lo = acc[2u * i], hi = acc[2u * i + 1u];
    const bool neg = (hi & 0x80000000u) != 0u;
    if (neg) {  // negate the 64-bit value
      lo = ~lo + 1u;
      hi = ~hi + (lo == 0u ? 1u : 0u);
    }
    const float mag = float(hi) * 4294967296.0 + float(lo);
    v = ldexp(neg ? -mag : mag, -e);
  }
  dx[i] = pc.accumulate != 0u ? dx[i] + v : v;
}
