#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
#extension GL_EXT_control_flow_attributes : require
// Gradient of y = a (op) b for one input (WRT 0: a, 1: b). Without broadcasting it is
// element-wise; with it, each element of that input sums dy over the broadcast dims in a fixed
// order (no atomics, so the result is the same run to run): one invocation per element (and
// chunk of its terms, for sums longer than lavapipe's loop limit allows), or,
// with ROW_CHUNKS (rows a multiple of EW_CHUNK long and not broadcast in the target), one
// invocation per EW_CHUNK elements of a row with vec4 loads, in the same order of terms.
#include "epc.glsl"
#include "tensor_io.glsl"
#include "binary_ops.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const uint OP = 0;
layout(constant_id = 1) const uint WRT = 0;
layout(constant_id = 2) const bool BROADCAST = false;
layout(constant_id = 3) const bool ROW_CHUNKS = false;
EPC_INPUT(0, a)
EPC_INPUT(1, b)
EPC_INPUT(2, dy)
layout(std430, binding = 3) buffer DX { float dx[]; };
layout(std430, binding = 3) buffer DX4 { vec4 dx4[]; };
layout(push_constant) uniform P {
  uint n; uint accumulate; uint reduce_count;
  uint chunk;   // broadcast path: terms per invocation (reduce_count, or chunks of it)
  uvec4 dims;   // output dims
  uvec4 tdims;  // dims of the input receiving the gradient (1 where broadcast)
  uvec4 sa; uvec4 sb;
} p;
float part(float u, float v) { return binary_partial(OP, WRT, u, v); }

// Four consecutive row elements of an operand from its first index (splat where it is broadcast
// along the row).
vec4 row_a(uint i, uint k) { return p.sa.w != 0u ? READ4(a, i / 4u + k) : vec4(READ(a, i)); }
vec4 row_b(uint i, uint k) { return p.sb.w != 0u ? READ4(b, i / 4u + k) : vec4(READ(b, i)); }
vec4 part4(vec4 u, vec4 v) { return vec4(part(u.x, v.x), part(u.y, v.y), part(u.z, v.z), part(u.w, v.w)); }

// dy * d(op) of output element t + unflatten(r, rdims).
float term(uvec4 t, uvec4 rdims, uint r) {
  uvec4 c = t + unflatten(r, rdims);
  uint io = ((c.x * p.dims.y + c.y) * p.dims.z + c.z) * p.dims.w + c.w;
  uint ia = c.x * p.sa.x + c.y * p.sa.y + c.z * p.sa.z + c.w * p.sa.w;
  uint ib = c.x * p.sb.x + c.y * p.sb.y + c.z * p.sb.z + c.w * p.sb.w;
  return READ(dy, io) * part(READ(a, ia), READ(b, ib));
}
void main() {
  if (!BROADCAST) {
    uint first = ew_begin();
    if (first + EW_CHUNK <= p.n) {
      [[unroll]] for (uint k = 0u; k < EW_CHUNK / 4u; ++k) {
        uint q = first / 4u + k;
        vec4 u = READ4(a, q), v = READ4(b, q);
        vec4 g = READ4(dy, q) * vec4(part(u.x, v.x), part(u.y, v.y), part(u.z, v.z), part(u.w, v.w));
        dx4[q] = p.accumulate != 0u ? dx4[q] + g : g;
      }
    } else {
      for (uint i = first; i < p.n; ++i) {
        float g = READ(dy, i) * part(READ(a, i), READ(b, i));
        dx[i] = p.accumulate != 0u ? dx[i] + g : g;
      }
    }
    return;
  }
  uvec4 rdims = uvec4(p.tdims.x == 1u ? p.dims.x : 1u, p.tdims.y == 1u ? p.dims.y : 1u,
                     p.tdims.z == 1u ? p.dims.z : 1u, p.tdims.w == 1u ? p.dims.w : 1u);
  if (ROW_CHUNKS) {
    uint first = ew_begin();
    if (first >= p.n) return;
    uvec4 t = unflatten(first, p.tdims);
    vec4 g[EW_CHUNK / 4u];
    [[unroll]] for (uint k = 0u; k < EW_CHUNK / 4u; ++k) g[k] = vec4(0.0);
    for (uint r = 0u; r < p.reduce_count; ++r) {
      uvec4 c = t + unflatten(r, rdims);
      uint io = ((c.x * p.dims.y + c.y) * p.dims.z + c.z) * p.dims.w + c.w;
      uint ia = c.x * p.sa.x + c.y * p.sa.y + c.z * p.sa.z + c.w * p.sa.w;
      uint ib = c.x * p.sb.x + c.y * p.sb.y + c.z * p.sb.z + c.w * p.sb.w;
      [[unroll]] for (uint k = 0u; k < EW_CHUNK / 4u; ++k) g[k] += READ4(dy, io / 4u + k) * part4(row_a(ia, k), row_b(ib, k));
    }
    [[unroll]] for (uint k = 0u; k < EW_CHUNK / 4u; ++k) {
      uint q = first / 4u + k;
      dx4[q] = p.accumulate != 0u ? dx4[q] + g[k] : g[k];
    }
    return;
  }
  // One invocation per element and chunk of its terms: dx[j * n + i] is chunk j of element i
  // (one chunk: dx itself; more: partials that sum_splits adds in order).
  const uint f = flat_invocation(EPC_LOCAL);
  if (f >= p.n * ((p.reduce_count + p.chunk - 1u) / p.chunk)) return;
  const uint i = f % p.n, r0 = (f / p.n) * p.chunk, r1 = min(r0 + p.chunk, p.reduce_count);
  uvec4 t = unflatten(i, p.tdims);
  float g = 0.0;
  if (p.tdims.w == 1u && p.dims.w % 4u == 0u) {
    // Broadcast along whole rows of 4-multiples (the per-image and global sums): the same
    // terms added one by one in the same order, read 4 at a time and indexed once per row
    // (chunks are whole rows).
    for (uint r = r0; r < r1; r += p.dims.w) {
      uvec4 c = t + unflatten(r, rdims);
      uint io = ((c.x * p.dims.y + c.y) * p.dims.z + c.z) * p.dims.w;
      uint ia = c.x * p.sa.x + c.y * p.sa.y + c.z * p.sa.z;
      uint ib = c.x * p.sb.x + c.y * p.sb.y + c.z * p.sb.z;
      for (uint k = 0u; k < p.dims.w / 4u; ++k) {
        vec4 d = READ4(dy, io / 4u + k), q = part4(row_a(ia, k), row_b(ib, k));
        g += d.x * q.x;
        g += d.y * q.y;
        g += d.z * q.z;
        g += d.w * q.w;
      }
    }
  } else {
    for (uint r = r0; r < r1; ++r) g += term(t, rdims, r);
  }
  dx[f] = p.accumulate != 0u ? dx[f] + g : g;
}
