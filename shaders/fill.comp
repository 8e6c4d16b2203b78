#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// y = value
#include "epc.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(std430, binding = 0) writeonly buffer Out { float y[]; };
layout(std430, binding = 0) writeonly buffer Out4 { vec4 y4[]; };
layout(push_constant) uniform P { uint n; float value; } p;
void main() {
  uint b = ew_begin();
  if (b + EW_CHUNK <= p.n) {
    [[unroll]] for (uint k = 0u; k < EW_CHUNK / 4u; ++k) y4[b / 4u + k] = vec4(p.value);
  } else {
    for (uint i = b; i < p.n; ++i) y[i] = p.value;
  }
}
