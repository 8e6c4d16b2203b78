#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
#extension GL_EXT_control_flow_attributes : require
// One Adam step over a whole parameter bucket (Kingma & Ba 2015, bias-corrected).
// hyper = [lr, 1 / (1 - beta1^t), 1 / (1 - beta2^t)], written by the host before each step.
// MODE 0: L2 weight decay added to the gradient (PyTorch Adam); 1: decoupled (AdamW).
// Buckets are padded to a multiple of 4 floats, so every access is a whole vec4.
#include "epc.glsl"
#include "tensor_io.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const uint MODE = 0;
layout(std430, binding = 0) buffer Param { vec4 w[]; };
EPC_INPUT(1, g)
layout(std430, binding = 2) buffer M { vec4 m[]; };
layout(std430, binding = 3) buffer V { vec4 v[]; };
layout(std430, binding = 4) readonly buffer Hyper { float hyper[]; };
layout(push_constant) uniform P { uint n; float beta1; float beta2; float eps; float weight_decay; } p;
void main() {
  float lr = hyper[0], bc1 = hyper[1], bc2 = hyper[2];
  uint first = ew_begin() / 4u;
  [[unroll]] for (uint k = 0u; k < EW_CHUNK / 4u; ++k) {
    uint q = first + k;
    if (q * 4u >= p.n) break;
    vec4 wi = w[q], gi = READ4(g, q);
    if (MODE == 0u) gi += p.weight_decay * wi;
    vec4 mi = p.beta1 * m[q] + (1.0 - p.beta1) * gi;
    vec4 vi = p.beta2 * v[q] + (1.0 - p.beta2) * gi * gi;
    m[q] = mi;
    v[q] = vi;
    vec4 update = (mi * bc1) / (sqrt(vi * bc2) + p.eps);
    if (MODE == 1u) update += p.weight_decay * wi;
    w[q] = wi - lr * update;
  }
}
