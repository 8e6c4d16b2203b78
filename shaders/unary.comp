#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
#extension GL_EXT_control_flow_attributes : require
// y = f(x) for the element-wise functions of engine/ops/elementwise.hpp (OP selects f).
#include "epc.glsl"
#include "tensor_io.glsl"
#include "unary_ops.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const uint OP = 0;
EPC_INPUT(0, x)
layout(std430, binding = 1) writeonly buffer Y { float y[]; };
layout(std430, binding = 1) writeonly buffer Y4 { vec4 y4[]; };
layout(push_constant) uniform P { uint n; float a; float b; } p;
vec4 f4(vec4 v) {
  return vec4(unary_forward(OP, v.x, p.a, p.b), unary_forward(OP, v.y, p.a, p.b), unary_forward(OP, v.z, p.a, p.b),
              unary_forward(OP, v.w, p.a, p.b));
}
void main() {
  uint b = ew_begin();
  if (b + EW_CHUNK <= p.n) {
    [[unroll]] for (uint k = 0u; k < EW_CHUNK / 4u; ++k) y4[b / 4u + k] = f4(READ4(x, b / 4u + k));
  } else {
    for (uint i = b; i < p.n; ++i) y[i] = unary_forward(OP, READ(x, i), p.a, p.b);
  }
}
