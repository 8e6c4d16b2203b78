// The image (binding 0) and coordinate (binding 1) inputs of the general sampling kernels
// (common/grid_sample.glsl, common/grid_sample_bwd_coords.glsl): with SAMPLE_TEXEL uniform texel
// buffers (image R32F; coordinates R32F, or RGBA32F where the includer reads CRD4), a SIMD
// gather per tap on lavapipe; else storage buffers, a loop over the lanes per load.
#ifndef SAMPLE_INPUTS_GLSL
#define SAMPLE_INPUTS_GLSL
#ifdef SAMPLE_TEXEL
layout(binding = 0) uniform samplerBuffer img_t;
layout(binding = 1) uniform samplerBuffer crd_t;
#define IMG(i) texelFetch(img_t, int(i)).x
#define CRD(i) texelFetch(crd_t, int(i)).x
#define CRD4(i) texelFetch(crd_t, int(i))
#else
layout(std430, binding = 0) readonly buffer Img { float img[]; };
layout(std430, binding = 1) readonly buffer Crd { float crd[]; };
layout(std430, binding = 1) readonly buffer Crd4 { vec4 crd4[]; };
#define IMG(i) img[i]
#define CRD(i) crd[i]
#define CRD4(i) crd4[i]
#endif
#endif
