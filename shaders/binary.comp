#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
#extension GL_EXT_control_flow_attributes : require
// y = a (op) b with numpy-style broadcasting over dims of size 1 (strides 0). With ROW_CHUNKS
// (rows a multiple of EW_CHUNK long) a chunk lies in one row: vec4 loads, or one load splat
// where an operand is broadcast along the row.
#include "epc.glsl"
#include "tensor_io.glsl"
#include "binary_ops.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const uint OP = 0;
layout(constant_id = 1) const bool BROADCAST = false;
layout(constant_id = 2) const bool ROW_CHUNKS = false;
EPC_INPUT(0, a)
EPC_INPUT(1, b)
layout(std430, binding = 2) writeonly buffer Y { float y[]; };
layout(std430, binding = 2) writeonly buffer Y4 { vec4 y4[]; };
layout(push_constant) uniform P { uint n; uint pad0, pad1, pad2; uvec4 dims; uvec4 sa; uvec4 sb; } p;
vec4 f4(vec4 u, vec4 v) {
  return vec4(binary_forward(OP, u.x, v.x), binary_forward(OP, u.y, v.y), binary_forward(OP, u.z, v.z),
              binary_forward(OP, u.w, v.w));
}
void main() {
  uint first = ew_begin();
  if (!BROADCAST && first + EW_CHUNK <= p.n) {
    [[unroll]] for (uint k = 0u; k < EW_CHUNK / 4u; ++k) y4[first / 4u + k] = f4(READ4(a, first / 4u + k), READ4(b, first / 4u + k));
    return;
  }
  if (ROW_CHUNKS) {
    if (first >= p.n) return;
    uvec4 c = unflatten(first, p.dims);
    uint ia = c.x * p.sa.x + c.y * p.sa.y + c.z * p.sa.z + c.w * p.sa.w;
    uint ib = c.x * p.sb.x + c.y * p.sb.y + c.z * p.sb.z + c.w * p.sb.w;
    [[unroll]] for (uint k = 0u; k < EW_CHUNK / 4u; ++k) {
      vec4 u = p.sa.w != 0u ? READ4(a, ia / 4u + k) : vec4(READ(a, ia));
      vec4 v = p.sb.w != 0u ? READ4(b, ib / 4u + k) : vec4(READ(b, ib));
      y4[first / 4u + k] = f4(u, v);
    }
    return;
  }
  // Broadcast (or tail): walk the chunk with a running 4-D coordinate, one division per chunk.
  uvec4 c = unflatten(first, p.dims);
  for (uint i = first; i < min(first + EW_CHUNK, p.n); ++i) {
    uint ia = i, ib = i;
    if (BROADCAST) {
      ia = c.x * p.sa.x + c.y * p.sa.y + c.z * p.sa.z + c.w * p.sa.w;
      ib = c.x * p.sb.x + c.y * p.sb.y + c.z * p.sb.z + c.w * p.sb.w;
      if (++c.w == p.dims.w) {
        c.w = 0u;
        if (++c.z == p.dims.z) {
          c.z = 0u;
          if (++c.y == p.dims.y) { c.y = 0u; ++c.x; }
        }
      }
    }
    y[i] = binary_forward(OP, READ(a, ia), READ(b, ib));
  }
}
