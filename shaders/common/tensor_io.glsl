// Read-only float tensors, bound as storage buffers (a float and a vec4 view) or, in a shader's
// _texel variant (marked "// variant: texel", compiled with EPC_TEXEL by
// cmake/EmbedShaders.cmake), as RGBA32F uniform texel buffers: on lavapipe a texel fetch is a
// branch-free SIMD gather where a storage-buffer load is a loop over the lanes (docs/kernels.md,
// "Texel buffers"). The same loads in the same order either way: the same bits.
//   EPC_INPUT(binding, x)   declares tensor x
//   READ(x, i), READ4(x, v) float i, vec4 v (floats 4v .. 4v + 3) of x
#ifndef TENSOR_IO_GLSL
#define TENSOR_IO_GLSL
#ifdef EPC_TEXEL
#define EPC_INPUT(b, name) layout(binding = b) uniform samplerBuffer name##_texels;
#define READ(name, i) texelFetch(name##_texels, int((i) >> 2u))[(i) & 3u]
#define READ4(name, v) texelFetch(name##_texels, int(v))
#else
#define EPC_INPUT(b, name)                                               \
  layout(std430, binding = b) readonly buffer name##_floats { float name[]; }; \
  layout(std430, binding = b) readonly buffer name##_vec4s { vec4 name##4[]; };
#define READ(name, i) name[i]
#define READ4(name, v) name##4[v]
#endif
#endif
