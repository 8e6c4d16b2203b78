#version 450
#extension GL_GOOGLE_include_directive : require
// Generic direct conv2d forward, for any geometry and any device (the fallback of
// conv2d_direct). One invocation computes OCB output channels of one output pixel;
// consecutive invocations take consecutive pixels so that input loads are contiguous.
// Grid: x strides over pixels, y over channel blocks, z over batch images (from pc.n0).
#include "epc.glsl"
#include "conv2d_push.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const uint OCB = 8;
layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 1) readonly buffer Wt { float w[]; };
layout(std430, binding = 2) readonly buffer Bias { float bias[]; };
layout(std430, binding = 3) buffer Y { float y[]; };
void main() {
  const uint ocg = gl_WorkGroupID.y * OCB;
  const uint n = pc.n0 + gl_WorkGroupID.z;
  const uint ohw = pc.OH * pc.OW, kk = pc.KH * pc.KW;
  for (uint pix = gl_GlobalInvocationID.x; pix < ohw; pix += gl_NumWorkGroups.x * EPC_LOCAL) {
    const uint oy = pix / pc.OW, ox = pix % pc.OW;
    float acc[OCB];
    for (uint j = 0u; j < OCB; ++j) acc[j] = 0.0;
    const int iy0 = int(oy * pc.SH) - pc.PH, ix0 = int(ox * pc.SW) - pc.PW;
    for (uint c = 0u; c < pc.C; ++c) {
      const uint xbase = (n * pc.C + c) * pc.H * pc.W;
      for (uint ky = 0u; ky < pc.KH; ++ky) {
        const int iy = iy0 + int(ky * pc.DH);
        if (iy < 0 || iy >= int(pc.H)) continue;
        for (uint kx = 0u; kx < pc.KW; ++kx) {
          const int ix = ix0 + int(kx * pc.DW);
          if (ix < 0 || ix >= int(pc.W)) continue;
          const float xv = x[xbase + uint(iy) * pc.W + uint(ix)];
          const uint wbase = (c * pc.KH + ky) * pc.KW + kx;
          for (uint j = 0u; j < OCB; ++j)
            if (ocg + j < pc.OC) acc[j] += xv * w[(ocg + j) * pc.C * kk + wbase];
        }
      }
    }
    for (uint j = 0u; j < OCB; ++j) {
      const uint oc = ocg + j;
      if (oc >= pc.OC) break;
      const float b = (pc.flags & CONV_HAS_BIAS) != 0u ? bias[oc] : 0.0;
      const uint i = ((n * pc.OC + oc) * pc.OH + oy) * pc.OW + ox;
      y[i] = conv_activate((pc.flags & CONV_ACCUMULATE) != 0u ? y[i] + acc[j] + b : acc[j] + b);
    }
  }
}
