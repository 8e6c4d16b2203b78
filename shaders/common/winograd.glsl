// Winograd F(M x M, 3 x 3) (Lavin & Gray, "Fast Algorithms for Convolutional Neural Networks",
// 2016): an M x M output tile from an ALPHA x ALPHA input tile (ALPHA = M + 2) as
// Y = A^T [ (G g G^T) . (B^T d B) ] A, with the point matrices 0, +-1, +-2 (M = 2) and
// 0, +-1, +-2, +-4, +-5, fractions of 24 (M = 4); M is specialization constant 1 of every includer.
#ifndef WINOGRAD_GLSL
#define WINOGRAD_GLSL
layout(constant_id = 1) const uint M = 2u;
const uint ALPHA = M + 2u;
const uint AA = ALPHA * ALPHA;

// B^T (ALPHA x ALPHA), G (ALPHA x 3), A^T (M x ALPHA), row-major.
float bt(uint i, uint j) {
  if (M == 2u) {
    const float b[16] = float[16](1, 0, -1, 0, 0, 1, 1, 0, 0, -1, 1, 0, 0, 1, 0, -1);
    return b[i * 4u + j];
  }
  const float b[36] = float[36](4, 0, -5, 0, 1, 0,  0, -4, -4, 1, 1, 0,  0, 4, -4, -1, 1, 0,
                                0, -2, -1, 2, 1, 0,  0, 2, -1, -2, 1, 0,  0, 4, 0, -5, 0, 1);
  return b[i * 6u + j];
}
float gm(uint i, uint j) {
  if (M == 2u) {
    const float g[12] = float[12](1, 0, 0, 0.5, 0.5, 0.5, 0.5, -0.5, 0.5, 0, 0, 1);
    return g[i * 3u + j];
  }
  const float g[18] = float[18](0.25, 0, 0,  -1.0 / 6.0, -1.0 / 6.0, -1.0 / 6.0,  -1.0 / 6.0, 1.0 / 6.0, -1.0 / 6.0,
                                1.0 / 24.0, 1.0 / 12.0, 1.0 / 6.0,  1.0 / 24.0, -1.0 / 12.0, 1.0 / 6.0,  0, 0, 1);
  return g[i * 3u + j];
}
float at(uint i, uint j) {
  if (M == 2u) {
    const float a[8] = float[8](1, 1, 1, 0, 0, 1, -1, -1);
    return a[i * 4u + j];
  }
  const float a[24] = float[24](1, 1, 1, 1, 1, 0,  0, 1, -1, 2, -2, 0,  0, 1, 1, 4, 4, 0,  0, 1, -1, 8, -8, 1);
  return a[i * 6u + j];
}

// r[xi][j] = (B^T d B)[xi] of one ALPHA x ALPHA input tile d: the arithmetic (and so the bits)
// every input transform shares.
void transform_input_tile(const float d[AA], inout vec4 r[AA], uint j) {
  float bd[AA];  // B^T d
  [[unroll]] for (uint a = 0u; a < ALPHA; ++a)
    [[unroll]] for (uint b = 0u; b < ALPHA; ++b) {
      float s = 0.0;
      [[unroll]] for (uint k = 0u; k < ALPHA; ++k) s += bt(a, k) * d[k * ALPHA + b];
      bd[a * ALPHA + b] = s;
    }
  [[unroll]] for (uint a = 0u; a < ALPHA; ++a)
    [[unroll]] for (uint b = 0u; b < ALPHA; ++b) {
      float s = 0.0;
      [[unroll]] for (uint k = 0u; k < ALPHA; ++k) s += bd[a * ALPHA + k] * bt(b, k);
      r[a * ALPHA + b][j] = s;
    }
}
#endif
