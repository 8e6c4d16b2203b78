#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
#extension GL_EXT_control_flow_attributes : require
// Gradients of y = num / den', num = sum x m, den' = max(den, eps), den = sum of the
// (broadcast) mask, with g = dy[0]:
//   WRT 0 (x, one invocation per EW_CHUNK elements):  dx = g m / den'
//   WRT 1 (mask, one invocation per mask element):   dm = g (sum_c x_c - reps * y * [den > eps]) / den'
// (reps = the number of x elements each mask element covers: C when broadcast, else 1).
#include "epc.glsl"
#include "tensor_io.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const uint WRT = 0;
layout(constant_id = 1) const bool BCAST = false;
EPC_INPUT(0, x)
EPC_INPUT(1, m)
layout(std430, binding = 2) readonly buffer Aux { float aux[]; };  // num, den
layout(std430, binding = 3) readonly buffer DY { float dy[]; };
layout(std430, binding = 4) buffer DX { float dx[]; };
layout(push_constant) uniform P { uint n, chw, hw, reps; float eps; uint accumulate; } p;

void main() {
  const float den = max(aux[1], p.eps);
  const float g = dy[0] / den;
  if (WRT == 0u) {
    uint b = ew_begin();
    if (b >= p.n) return;
    // One division per chunk; the mask index then steps along (wrapping at each plane).
    uint hwpos = BCAST ? b % p.hw : 0u, mi = BCAST ? (b / p.chw) * p.hw : 0u, cpos = BCAST ? (b / p.hw) % p.reps : 0u;
    for (uint i = b; i < min(b + EW_CHUNK, p.n); ++i) {
      float v = g * READ(m, BCAST ? mi + hwpos : i);
      dx[i] = p.accumulate != 0u ? dx[i] + v : v;
      if (BCAST && ++hwpos == p.hw) {
        hwpos = 0u;
        if (++cpos == p.reps) { cpos = 0u; mi += p.hw; }
      }
    }
    return;
  }
  uint j = flat_invocation(EPC_LOCAL);
  uint count = BCAST ? p.n / p.reps : p.n;
  if (j >= count) return;
  float sx = 0.0;
  if (BCAST) {
    uint nn = j / p.hw, hw = j % p.hw;
    for (uint c = 0u; c < p.reps; ++c) sx += READ(x, nn * p.chw + c * p.hw + hw);
  } else {
    sx = READ(x, j);
  }
  const float y = aux[0] / den;
  float v = g * (sx - (aux[1] > p.eps ? float(p.reps) * y : 0.0));
  dx[j] = p.accumulate != 0u ? dx[j] + v : v;
}
