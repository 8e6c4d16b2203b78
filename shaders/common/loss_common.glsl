// Shared pieces of the EPC loss shaders (hmp/photometric, hmp/smoothness, hmp/normals,
// hmp/losses). Stencil kernels give each invocation a run of LOSS_RUN consecutive pixels of
// one image row, loaded as one vec4 plus two side taps when rows are 16-byte aligned.
#ifndef LOSS_COMMON_GLSL
#define LOSS_COMMON_GLSL
#include "epc.glsl"
#include "tensor_io.glsl"

// Stencil kernels run 8 x 8 workgroups: x counts runs along a row (8 consecutive runs = 32
// pixels share one 8-lane SIMD chunk), y counts rows (or blocks of rows), the workgroup's z
// is the plane. The 3-D grid spares the per-invocation integer divisions that decomposing a
// flat index needs (x86 has no SIMD integer division: lavapipe does them lane by lane).
// Measured with valgrind instruction counts on lavapipe (Mesa 22.3, LLVM 15, AVX2), SSIM
// forward on 4x3x128x416: the SSIM arithmetic is ~7% of the instructions, the loads (each a
// per-lane bounds-checked gather) most of the rest; loading the centre 4 as one vec4 instead
// of 4 scalars saved 22%, loading each input row once per block of 8 output rows instead of
// 3 times per row saved 40%. So: few loads per output, the run kept in registers.
#define LOSS_LX 8
#define LOSS_LY 8
#define LOSS_RUN 4

// Mirror index without repeating the edge sample (numpy/torch "reflect": -1 -> 1, n -> n - 2),
// valid for i in [-1, n] and n >= 2; anything further out is clamped into the image (such
// taps only feed outputs that are never stored).
int reflect_index(int i, int n) {
  i = i < 0 ? -i : i;
  i = i >= n ? 2 * n - 2 - i : i;
  return clamp(i, 0, n - 1);
}

// How many of the three taps p-1, p, p+1 of a reflect-padded 3-tap box filter centred at p
// read sample q (p, q in [0, n)): 1 when |p - q| <= 1, plus one where the mirrored tap lands
// (p = 0 reads q = 1 twice, p = n - 1 reads q = n - 2 twice). The adjoint of the padded box
// filter is the gather sum over p of count * value(p).
float reflect_count(int p, int q, int n) {
  if (p < 0 || p >= n || abs(p - q) > 1) return 0.0;
  float c = 1.0;
  if (p == 0 && q == 1) c += 1.0;
  if (p == n - 1 && q == n - 2) c += 1.0;
  return c;
}

// A run of LOSS_RUN pixels: plane (n * C + c, or n), row y, first column x0.
struct PixelRun {
  uint plane;
  int y;
  int x0;
};

// This invocation's run in the grid (ceil(ceil(W / 4) / 8), ceil(H / 8), planes) of
// hmp::detail::run_grid; false outside the image.
bool pixel_run(uint H, uint W, out PixelRun r) {
  r.x0 = int((gl_WorkGroupID.x * uint(LOSS_LX) + gl_LocalInvocationID.x) * uint(LOSS_RUN));
  r.y = int(gl_WorkGroupID.y * uint(LOSS_LY) + gl_LocalInvocationID.y);
  r.plane = gl_WorkGroupID.z;
  return r.x0 < int(W) && r.y < int(H);
}

// The same with a block of `rows` rows per invocation (first row r.y): the grid's y counts
// blocks, ceil(H / (8 rows)) workgroups.
bool pixel_block(uint H, uint W, int rows, out PixelRun r) {
  r.x0 = int((gl_WorkGroupID.x * uint(LOSS_LX) + gl_LocalInvocationID.x) * uint(LOSS_RUN));
  r.y = int(gl_WorkGroupID.y * uint(LOSS_LY) + gl_LocalInvocationID.y) * rows;
  r.plane = gl_WorkGroupID.z;
  return r.x0 < int(W) && r.y < int(H);
}

// This invocation's pixel in the grid (ceil(W / 8), ceil(H / 8), N) of hmp::detail::pixel_grid.
bool grid_pixel(uint H, uint W, out uint n, out int y, out int x) {
  x = int(gl_WorkGroupID.x * uint(LOSS_LX) + gl_LocalInvocationID.x);
  y = int(gl_WorkGroupID.y * uint(LOSS_LY) + gl_LocalInvocationID.y);
  n = gl_WorkGroupID.z;
  return x < int(W) && y < int(H);
}

float sign0(float v) { return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0); }

// Loads the six samples x0-1 .. x0+4 of the row starting at `base` into v[0..5], mirrored at
// the image borders. With vec4 (rows 16-byte aligned: W % 4 == 0, x0 % 4 == 0) the middle
// four come in one vec4 load.
#define LOAD6_REFLECT(BUF, BUF4, VEC, base, x0, W, v)                               \
  {                                                                                 \
    v[0] = READ(BUF, (base) + uint(reflect_index((x0)-1, int(W))));                 \
    if (VEC) {                                                                      \
      vec4 m_ = READ4(BUF, ((base) + uint(x0)) / 4u);                               \
      v[1] = m_.x; v[2] = m_.y; v[3] = m_.z; v[4] = m_.w;                           \
    } else {                                                                        \
      [[unroll]] for (int k_ = 0; k_ < 4; ++k_)                                     \
        v[1 + k_] = READ(BUF, (base) + uint(reflect_index((x0) + k_, int(W))));     \
    }                                                                               \
    v[5] = READ(BUF, (base) + uint(reflect_index((x0) + 4, int(W))));               \
  }

// The same six samples, reading zero outside [0, W).
#define LOAD6_ZERO(BUF, BUF4, VEC, base, x0, W, v)                                  \
  {                                                                                 \
    v[0] = (x0) >= 1 ? READ(BUF, (base) + uint((x0)-1)) : 0.0;                      \
    if (VEC) {                                                                      \
      vec4 m_ = READ4(BUF, ((base) + uint(x0)) / 4u);                               \
      v[1] = m_.x; v[2] = m_.y; v[3] = m_.z; v[4] = m_.w;                           \
    } else {                                                                        \
      [[unroll]] for (int k_ = 0; k_ < 4; ++k_)                                     \
        v[1 + k_] = (x0) + k_ < int(W) ? READ(BUF, (base) + uint((x0) + k_)) : 0.0; \
    }                                                                               \
    v[5] = (x0) + 4 < int(W) ? READ(BUF, (base) + uint((x0) + 4)) : 0.0;            \
  }

// The eight samples x0-2 .. x0+5, reading zero outside [0, W).
#define LOAD8_ZERO(BUF, BUF4, VEC, base, x0, W, v)                                  \
  {                                                                                 \
    v[0] = (x0) >= 2 ? READ(BUF, (base) + uint((x0)-2)) : 0.0;                      \
    v[1] = (x0) >= 1 ? READ(BUF, (base) + uint((x0)-1)) : 0.0;                      \
    if (VEC) {                                                                      \
      vec4 m_ = READ4(BUF, ((base) + uint(x0)) / 4u);                               \
      v[2] = m_.x; v[3] = m_.y; v[4] = m_.z; v[5] = m_.w;                           \
    } else {                                                                        \
      [[unroll]] for (int k_ = 0; k_ < 4; ++k_)                                     \
        v[2 + k_] = (x0) + k_ < int(W) ? READ(BUF, (base) + uint((x0) + k_)) : 0.0; \
    }                                                                               \
    v[6] = (x0) + 4 < int(W) ? READ(BUF, (base) + uint((x0) + 4)) : 0.0;            \
    v[7] = (x0) + 5 < int(W) ? READ(BUF, (base) + uint((x0) + 5)) : 0.0;            \
  }

// The four samples x0 .. x0+3 (zero past W).
#define LOAD4(BUF, BUF4, VEC, base, x0, W, v)                                       \
  {                                                                                 \
    if (VEC) {                                                                      \
      vec4 m_ = READ4(BUF, ((base) + uint(x0)) / 4u);                               \
      v[0] = m_.x; v[1] = m_.y; v[2] = m_.z; v[3] = m_.w;                           \
    } else {                                                                        \
      [[unroll]] for (int k_ = 0; k_ < 4; ++k_)                                     \
        v[k_] = (x0) + k_ < int(W) ? READ(BUF, (base) + uint((x0) + k_)) : 0.0;     \
    }                                                                               \
  }

// Stores v[0..3] at x0 .. x0+3 (only those inside the row); `acc` adds to what is there.
#define STORE4(BUF, BUF4, VEC, base, x0, W, v, acc)                                 \
  {                                                                                 \
    if (VEC) {                                                                      \
      uint q_ = ((base) + uint(x0)) / 4u;                                          \
      vec4 m_ = vec4(v[0], v[1], v[2], v[3]);                                       \
      BUF4[q_] = (acc) ? BUF4[q_] + m_ : m_;                                       \
    } else {                                                                        \
      [[unroll]] for (int k_ = 0; k_ < 4; ++k_)                                     \
        if ((x0) + k_ < int(W)) {                                                   \
          uint i_ = (base) + uint((x0) + k_);                                      \
          BUF[i_] = (acc) ? BUF[i_] + v[k_] : v[k_];                               \
        }                                                                           \
    }                                                                               \
  }

#endif
