#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
#extension GL_EXT_control_flow_attributes : require
// dx (=, or += when accumulate) dy * f'(x), with f' written from x or from y = f(x).
#include "epc.glsl"
#include "tensor_io.glsl"
#include "unary_ops.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const uint OP = 0;
EPC_INPUT(0, x)
EPC_INPUT(1, y)
EPC_INPUT(2, dy)
layout(std430, binding = 3) buffer DX { float dx[]; };
layout(std430, binding = 3) buffer DX4 { vec4 dx4[]; };
layout(push_constant) uniform P { uint n; float a; float b; uint accumulate; } p;
float d(float xv, float yv) { return unary_derivative(OP, xv, yv, p.a, p.b); }
void main() {
  uint b = ew_begin();
  if (b + EW_CHUNK <= p.n) {
    [[unroll]] for (uint k = 0u; k < EW_CHUNK / 4u; ++k) {
      uint q = b / 4u + k;
      vec4 xv = READ4(x, q), yv = READ4(y, q);
      vec4 g = READ4(dy, q) * vec4(d(xv.x, yv.x), d(xv.y, yv.y), d(xv.z, yv.z), d(xv.w, yv.w));
      dx4[q] = p.accumulate != 0u ? dx4[q] + g : g;
    }
  } else {
    for (uint i = b; i < p.n; ++i) {
      float g = READ(dy, i) * d(READ(x, i), READ(y, i));
      dx[i] = p.accumulate != 0u ? dx[i] + g : g;
    }
  }
}
