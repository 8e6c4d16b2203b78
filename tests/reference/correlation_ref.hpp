#pragma once
// Plain C++ reference of ops::correlation (PWC-Net cost volume), in any floating type.
#include <cstdint>
#include <vector>

namespace epc::ref {

// a, b [N,C,H,W] (row-major) -> [N,(2d+1)^2,H,W]:
// out[n, (dy+d)*(2d+1) + dx+d, y, x] = (1/C) sum_c a[n,c,y,x] * b[n,c,y+dy,x+dx] (b is 0 outside).
template <class T>
std::vector<T> correlation(const std::vector<T>& a, const std::vector<T>& b, int64_t N, int64_t C, int64_t H,
                           int64_t W, int d) {
  const int64_t D = 2 * d + 1, K = D * D;
  std::vector<T> out(size_t(N * K * H * W), T(0));
  for (int64_t n = 0; n < N; ++n)
    for (int64_t dy = -d; dy <= d; ++dy)
      for (int64_t dx = -d; dx <= d; ++dx) {
        const int64_t k = (dy + d) * D + dx + d;
        for (int64_t y = 0; y < H; ++y)
          for (int64_t x = 0; x < W; ++x) {
            const int64_t yy = y + dy, xx = x + dx;
            if (yy < 0 || yy >= H || xx < 0 || xx >= W) continue;
            T s = 0;
            for (int64_t c = 0; c < C; ++c)
              s += a[size_t(((n * C + c) * H + y) * W + x)] * b[size_t(((n * C + c) * H + yy) * W + xx)];
            out[size_t(((n * K + k) * H + y) * W + x)] = s / T(C);
          }
      }
  return out;
}

// Gradients of sum(g * correlation(a, b)) (g [N,(2d+1)^2,H,W]):
//   da[n,c,q] = (1/C) sum_k g[n,k,q] b[n,c,q+delta_k],  db[n,c,p] = (1/C) sum_k g[n,k,p-delta_k] a[n,c,p-delta_k].
template <class T>
void correlation_backward(const std::vector<T>& a, const std::vector<T>& b, const std::vector<T>& g, int64_t N,
                          int64_t C, int64_t H, int64_t W, int d, std::vector<T>& da, std::vector<T>& db) {
  const int64_t D = 2 * d + 1, K = D * D;
  da.assign(size_t(N * C * H * W), T(0));
  db.assign(size_t(N * C * H * W), T(0));
  for (int64_t n = 0; n < N; ++n)
    for (int64_t dy = -d; dy <= d; ++dy)
      for (int64_t dx = -d; dx <= d; ++dx) {
        const int64_t k = (dy + d) * D + dx + d;
        for (int64_t y = 0; y < H; ++y)
          for (int64_t x = 0; x < W; ++x) {
            const int64_t yy = y + dy, xx = x + dx;
            if (yy < 0 || yy >= H || xx < 0 || xx >= W) continue;
            const T gk = g[size_t(((n * K + k) * H + y) * W + x)] / T(C);
            for (int64_t c = 0; c < C; ++c) {
              const size_t q = size_t(((n * C + c) * H + y) * W + x), p = size_t(((n * C + c) * H + yy) * W + xx);
              da[q] += gk * b[p];
              db[p] += gk * a[q];
            }
          }
      }
}

}  // namespace epc::ref
