#version 450
#extension GL_GOOGLE_include_directive : require
// Generic gradient of conv2d for its input, for any geometry and any device (the fallback of
// conv2d_direct in its transposed mode): a gather, one invocation per input element summing
// over the output pixels and channels that read it, in a fixed order (no atomics).
// Grid: x strides over pixels, y over input channels, z over batch images (from pc.n0).
#include "epc.glsl"
#include "conv2d_push.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(std430, binding = 0) readonly buffer DY { float dy[]; };
layout(std430, binding = 1) readonly buffer Wt { float w[]; };
layout(std430, binding = 2) buffer DX { float dx[]; };
void main() {
  const uint c = gl_WorkGroupID.y;
  const uint n = pc.n0 + gl_WorkGroupID.z;
  const uint hw = pc.H * pc.W;
  for (uint pix = gl_GlobalInvocationID.x; pix < hw; pix += gl_NumWorkGroups.x * EPC_LOCAL) {
    const int iy = int(pix / pc.W), ix = int(pix % pc.W);
    float acc = 0.0;
    for (uint ky = 0u; ky < pc.KH; ++ky) {
      const int ty = iy + pc.PH - int(ky * pc.DH);
      if (ty < 0 || ty % int(pc.SH) != 0) continue;
      const uint oy = uint(ty) / pc.SH;
      if (oy >= pc.OH) continue;
      for (uint kx = 0u; kx < pc.KW; ++kx) {
        const int tx = ix + pc.PW - int(kx * pc.DW);
        if (tx < 0 || tx % int(pc.SW) != 0) continue;
        const uint ox = uint(tx) / pc.SW;
        if (ox >= pc.OW) continue;
        for (uint oc = 0u; oc < pc.OC; ++oc)
          acc += dy[((n * pc.OC + oc) * pc.OH + oy) * pc.OW + ox] * w[((oc * pc.C + c) * pc.KH + ky) * pc.KW + kx];
      }
    }
    const uint i = (n * pc.C + c) * hw + pix;
    dx[i] = (pc.flags & CONV_ACCUMULATE) != 0u ? dx[i] + acc : acc;
  }
}
