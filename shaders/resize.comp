#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
#extension GL_EXT_control_flow_attributes : require
// Resize forward: MODE 0 bilinear (align_corners = False), 1 nearest. Each invocation writes
// a run of 4 consecutive outputs of one row (one vec4 store when W2 % 4 == 0).
#include "epc.glsl"
#include "tensor_io.glsl"
#include "resize.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const uint MODE = 0u;
layout(constant_id = 1) const bool VEC4 = false;  // W2 % 4 == 0
EPC_INPUT(0, x)
layout(std430, binding = 1) writeonly buffer Y { float y[]; };
layout(std430, binding = 1) writeonly buffer Y4 { vec4 y4[]; };

void main() {
  const uint t = flat_invocation(EPC_LOCAL);
  const uint run = t % pc.runs;
  const uint row = t / pc.runs;  // plane * H2 + oy
  if (row >= pc.planes * pc.H2) return;
  const uint plane = row / pc.H2, oy = row % pc.H2;
  const uint in_base = plane * pc.H * pc.W;
  vec4 v = vec4(0.0);
  if (MODE == 0u) {
    uint y0, y1;
    float ly;
    bilinear_src(oy, pc.sh, pc.H, y0, y1, ly);
    const uint r0 = in_base + y0 * pc.W, r1 = in_base + y1 * pc.W;
    [[unroll]] for (uint k = 0u; k < 4u; ++k) {
      const uint ox = min(run * 4u + k, pc.W2 - 1u);
      uint x0, x1;
      float lx;
      bilinear_src(ox, pc.sw, pc.W, x0, x1, lx);
      const float top = (1.0 - lx) * READ(x, r0 + x0) + lx * READ(x, r0 + x1);
      const float bot = (1.0 - lx) * READ(x, r1 + x0) + lx * READ(x, r1 + x1);
      v[k] = (1.0 - ly) * top + ly * bot;
    }
  } else {
    const uint r = in_base + nearest_src(oy, pc.sh, pc.H, pc.H2) * pc.W;
    [[unroll]] for (uint k = 0u; k < 4u; ++k) {
      const uint ox = min(run * 4u + k, pc.W2 - 1u);
      v[k] = READ(x, r + nearest_src(ox, pc.sw, pc.W, pc.W2));
    }
  }
  const uint ob = row * pc.W2 + run * 4u;
  if (VEC4) {
    y4[ob / 4u] = v;
  } else {
    [[unroll]] for (uint k = 0u; k < 4u; ++k)
      if (run * 4u + k < pc.W2) y[ob + k] = v[k];
  }
}
