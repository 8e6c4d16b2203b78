// Bilinear sampling shared by the grid_sample / flow_warp shaders (push block must match
// SamplePush in engine/ops/warp.cpp).
//
// A sample at (x, y) (absolute pixels, centres at integers) reads the four taps
// (x0, y0), (x0+1, y0), (x0, y0+1), (x0+1, y0+1), x0 = floor(x), with weights from
// fx = x - x0, fy = y - y0; taps outside the image read 0. The sample is valid when
// 0 <= x <= W-1 and 0 <= y <= H-1 (every tap of non-zero weight lies inside).
// Non-finite coordinates (tested on the bits, immune to fast-math) are moved to (-2, -2),
// where all taps are outside: the sample is 0, invalid, and every gradient through it is 0.
// Finite coordinates are clamped to [-2, W+1] x [-2, H+1], which changes nothing (the sample
// is identically 0 beyond) but keeps the integer conversion in range.
#ifndef SAMPLE_GLSL
#define SAMPLE_GLSL
layout(push_constant) uniform SamplePush {
  uint N, C, H, W;   // image
  uint Ho, Wo;       // output (and coords / flow) plane
  uint runs;         // runs of R output pixels per image (ceil(Ho * Wo / R); R = 4, or 1 with PIX1)
  uint accumulate;   // backward: add into the gradient
  uint hdr;          // image backward: index of the fixed-point header in the accumulator
  uint count;        // image backward: floats of dy (max pass) or of the image (convert pass)
  uint bx, by;       // tiled forward: blocks of L x RB output pixels per row / column
} pc;

struct Taps {
  uint o00, o01, o10, o11;  // offsets in the image plane (0 for taps outside)
  bool m00, m01, m10, m11;  // tap inside the image
  float fx, fy;
  int x0, y0;               // floor of the (clamped) coordinates
  bool valid, finite;
};

bool finite_bits(float v) { return (floatBitsToUint(v) & 0x7f800000u) != 0x7f800000u; }

Taps bilinear_taps(float x, float y) {
  Taps t;
  const bool finite = finite_bits(x) && finite_bits(y);
  x = finite ? clamp(x, -2.0, float(pc.W) + 1.0) : -2.0;
  y = finite ? clamp(y, -2.0, float(pc.H) + 1.0) : -2.0;
  const float xf = floor(x), yf = floor(y);
  t.fx = x - xf;
  t.fy = y - yf;
  const int x0 = int(xf), y0 = int(yf), W = int(pc.W), H = int(pc.H);
  const bool ix0 = x0 >= 0 && x0 < W, ix1 = x0 + 1 >= 0 && x0 + 1 < W;
  const bool iy0 = y0 >= 0 && y0 < H, iy1 = y0 + 1 >= 0 && y0 + 1 < H;
  t.m00 = ix0 && iy0;
  t.m01 = ix1 && iy0;
  t.m10 = ix0 && iy1;
  t.m11 = ix1 && iy1;
  t.o00 = t.m00 ? uint(y0 * W + x0) : 0u;
  t.o01 = t.m01 ? uint(y0 * W + x0 + 1) : 0u;
  t.o10 = t.m10 ? uint((y0 + 1) * W + x0) : 0u;
  t.o11 = t.m11 ? uint((y0 + 1) * W + x0 + 1) : 0u;
  t.x0 = x0;
  t.y0 = y0;
  t.finite = finite;
  t.valid = finite && x >= 0.0 && x <= float(W - 1) && y >= 0.0 && y <= float(H - 1);
  return t;
}
#endif
