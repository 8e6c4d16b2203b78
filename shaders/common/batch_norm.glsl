// Push constants shared by the batch_norm shaders (engine/ops/batch_norm.cpp).
// A channel's N*HW values are cut into N*Q chunks: chunk (n, q) is [q*L, min((q+1)*L, HW))
// of plane (n, c). Partials of chunk (n, q) of channel c sit at index (c*N + n)*Q + q.
#ifndef BATCH_NORM_GLSL
#define BATCH_NORM_GLSL
layout(push_constant) uniform BnPush {
  uint N, C, HW, Q;
  uint L;             // chunk length
  float momentum;     // running = (1 - momentum) * running + momentum * batch
  float eps;
  uint flags;         // bit 0: accumulate dx, bit 1: accumulate dgamma, bit 2: accumulate dbeta
} pc;

// The backward of a fused relu: dy times relu'(x) = (y > 0 ? 1 : 0), as unary_bwd computes it.
float relu_mask(float dy, float y) { return dy * (y > 0.0 ? 1.0 : 0.0); }
vec4 relu_mask(vec4 dy, vec4 y) { return dy * vec4(greaterThan(y, vec4(0.0))); }

// First index >= begin (and <= end) of plane `base` whose element is 16-byte aligned.
uint bn_aligned(uint base, uint begin, uint end) { return min(end, (base + begin + 3u) / 4u * 4u - base); }
#endif
