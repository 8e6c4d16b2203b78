#include "infer/trajectory.hpp"

namespace epc::infer {

Mat4 identity4() { return {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}; }

Mat4 mul4(const Mat4& a, const Mat4& b) {
  Mat4 c{};
  for (int r = 0; r < 4; ++r)
    for (int k = 0; k < 4; ++k)
      for (int j = 0; j < 4; ++j) c[size_t(4 * r + j)] += a[size_t(4 * r + k)] * b[size_t(4 * k + j)];
  return c;
}

Mat4 invert_rigid(const Mat4& t) {
  Mat4 inv = identity4();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) inv[size_t(4 * r + c)] = t[size_t(4 * c + r)];
  for (int r = 0; r < 3; ++r) {
    double s = 0;
    for (int c = 0; c < 3; ++c) s += inv[size_t(4 * r + c)] * t[size_t(4 * c + 3)];
    inv[size_t(4 * r + 3)] = -s;
  }
  return inv;
}

data::Pose34 to_pose34(const Mat4& m) {
  data::Pose34 p{};
  for (size_t i = 0; i < 12; ++i) p[i] = m[i];
  return p;
}

}  // namespace epc::infer
