#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
#extension GL_EXT_control_flow_attributes : require
// First pass of hmp::masked_mean: partial j sums x * m and m over the contiguous chunk
// [j * chunk, (j + 1) * chunk) of x's elements in order (chunk a multiple of 16), m broadcast
// over channels when BCAST (mask [N,1,H,W] for x [N,C,H,W]: m index = n * HW + hw). Fixed
// chunks and a fixed order: the same bits on every replay.
#include "epc.glsl"
#include "tensor_io.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const bool BCAST = false;
layout(constant_id = 1) const bool VEC = false;  // chunk and (broadcast) HW multiples of 4
EPC_INPUT(0, x)
EPC_INPUT(1, m)
layout(std430, binding = 2) writeonly buffer Part { vec2 part[]; };
layout(push_constant) uniform P { uint n, parts, chunk, chw, hw, reps; } p;

// Walks the mask index along x's flat index i without dividing per element: mrow + hwpos
// with hwpos in [0, hw) and the channel counter cpos in [0, reps).
struct MaskWalk {
  uint mrow, hwpos, cpos;
};
MaskWalk mask_walk(uint i) {
  MaskWalk w;
  w.hwpos = i % p.hw;
  w.cpos = (i / p.hw) % p.reps;
  w.mrow = (i / p.chw) * p.hw;
  return w;
}
void mask_step(inout MaskWalk w, uint step) {
  w.hwpos += step;
  if (w.hwpos == p.hw) {
    w.hwpos = 0u;
    if (++w.cpos == p.reps) {
      w.cpos = 0u;
      w.mrow += p.hw;
    }
  }
}

void main() {
  uint j = flat_invocation(EPC_LOCAL);
  if (j >= p.parts) return;
  uint begin = j * p.chunk, end = min(begin + p.chunk, p.n);
  MaskWalk w = mask_walk(begin);
  vec4 num4 = vec4(0.0), den4 = vec4(0.0);
  uint i = begin;
  if (VEC) {
    for (; i + 4u <= end; i += 4u) {
      vec4 mv = READ4(m, (BCAST ? w.mrow + w.hwpos : i) / 4u);
      num4 += READ4(x, i / 4u) * mv;
      den4 += mv;
      if (BCAST) mask_step(w, 4u);
    }
  }
  float num = (num4.x + num4.y) + (num4.z + num4.w), den = (den4.x + den4.y) + (den4.z + den4.w);
  for (; i < end; ++i) {
    float mv = READ(m, BCAST ? w.mrow + w.hwpos : i);
    num += READ(x, i) * mv;
    den += mv;
    if (BCAST) mask_step(w, 1u);
  }
  part[j] = vec2(num, den);
}
