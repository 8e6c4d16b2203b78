#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
#extension GL_EXT_control_flow_attributes : require
// Gradient of hmp::smoothness with respect to d (the image is not differentiated), as a
// gather: with c(p) = sign(difference at p) * weight(p) / count (0 where the term does not
// exist), each d(q) collects
//   order 1: c_x(q - x) - c_x(q) + c_y(q - y) - c_y(q)
//   order 2: c_x(q - x) - 2 c_x(q) + c_x(q + x) + c_y(q - y) - 2 c_y(q) + c_y(q + y)
// (sign(0) = 0), times the upstream scalar gradient. Rows are loaded once per run.
#include "loss_smoothness.glsl"
layout(local_size_x = LOSS_LX, local_size_y = LOSS_LY) in;
layout(constant_id = 0) const uint ORDER = 1;
layout(constant_id = 1) const bool VEC = false;
EPC_INPUT(0, d)
EPC_INPUT(1, img)
layout(std430, binding = 2) readonly buffer DY { float dy[]; };
layout(std430, binding = 3) buffer DX { float dx[]; };
layout(std430, binding = 3) buffer DX4 { vec4 dx4[]; };
layout(push_constant) uniform P { uint N, K, C, H, W; float inv_nx, inv_ny; uint accumulate; } p;

// Row yy (clamped into the image; callers mask rows outside) of the plane at x0 .. x0+3.
#define ROW4(BUF, BUF4, plane_base, yy, v) LOAD4(BUF, BUF4, VEC, (plane_base) + uint(clamp(yy, 0, int(p.H) - 1)) * p.W, r.x0, p.W, v)

void main() {
  PixelRun r;
  if (!pixel_run(p.H, p.W, r)) return;
  const uint HW = p.H * p.W;
  const int W = int(p.W), H = int(p.H);
  const uint n = r.plane / p.K;
  const uint db = r.plane * HW, drow = db + uint(r.y) * p.W;
  const float inv_c = 1.0 / float(p.C);
  float out_v[4];
  if (ORDER == 1u) {
    // x: c_x at p = x0-1 .. x0+3 (index j = p - x0 + 1), from row y at x0-1 .. x0+4.
    float dv[6], gx[5] = float[5](0.0, 0.0, 0.0, 0.0, 0.0);
    LOAD6_ZERO(d, d4, VEC, drow, r.x0, p.W, dv);
    // y: c_y at rows y-1 (up) and y, from rows y-1, y, y+1 at x0 .. x0+3.
    float du[4], dc[4], dn[4], gu[4] = float[4](0.0, 0.0, 0.0, 0.0), gc[4] = gu;
    ROW4(d, d4, db, r.y - 1, du);
    ROW4(d, d4, db, r.y, dc);
    ROW4(d, d4, db, r.y + 1, dn);
    for (uint c = 0u; c < p.C; ++c) {
      const uint ib = (n * p.C + c) * HW;
      float iv[6], iu[4], ic[4], in_[4];
      LOAD6_ZERO(img, img4, VEC, ib + uint(r.y) * p.W, r.x0, p.W, iv);
      ROW4(img, img4, ib, r.y - 1, iu);
      ROW4(img, img4, ib, r.y, ic);
      ROW4(img, img4, ib, r.y + 1, in_);
      [[unroll]] for (int j = 0; j < 5; ++j) gx[j] += abs(iv[j + 1] - iv[j]);
      [[unroll]] for (int k = 0; k < 4; ++k) {
        gu[k] += abs(ic[k] - iu[k]);
        gc[k] += abs(in_[k] - ic[k]);
      }
    }
    float cx[5];
    [[unroll]] for (int j = 0; j < 5; ++j) {
      int px = r.x0 - 1 + j;
      cx[j] = (px >= 0 && px + 1 < W) ? sign0(dv[j + 1] - dv[j]) * exp(-gx[j] * inv_c) * p.inv_nx : 0.0;
    }
    [[unroll]] for (int k = 0; k < 4; ++k) {
      float cu = r.y >= 1 ? sign0(dc[k] - du[k]) * exp(-gu[k] * inv_c) * p.inv_ny : 0.0;
      float cc = r.y + 1 < H ? sign0(dn[k] - dc[k]) * exp(-gc[k] * inv_c) * p.inv_ny : 0.0;
      out_v[k] = cx[k] - cx[k + 1] + cu - cc;
    }
  } else {
    // x: c_x at p = x0-1 .. x0+4 (j = p - x0 + 1) from x0-2 .. x0+5 of row y.
    float dv[8], gx[6] = float[6](0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    LOAD8_ZERO(d, d4, VEC, drow, r.x0, p.W, dv);
    // y: c_y at rows y-1, y, y+1 from rows y-2 .. y+2 (index t = row - y + 2).
    float dr[5][4], gy[3][4];
    [[unroll]] for (int t = 0; t < 5; ++t) ROW4(d, d4, db, r.y - 2 + t, dr[t]);
    [[unroll]] for (int t = 0; t < 3; ++t) gy[t] = float[4](0.0, 0.0, 0.0, 0.0);
    for (uint c = 0u; c < p.C; ++c) {
      const uint ib = (n * p.C + c) * HW;
      float iv[8], ir[5][4];
      LOAD8_ZERO(img, img4, VEC, ib + uint(r.y) * p.W, r.x0, p.W, iv);
      [[unroll]] for (int t = 0; t < 5; ++t) ROW4(img, img4, ib, r.y - 2 + t, ir[t]);
      [[unroll]] for (int j = 0; j < 6; ++j) gx[j] += abs(iv[j + 2] - iv[j]);
      [[unroll]] for (int t = 0; t < 3; ++t)
        [[unroll]] for (int k = 0; k < 4; ++k) gy[t][k] += abs(ir[t + 2][k] - ir[t][k]);
    }
    float cx[6];
    [[unroll]] for (int j = 0; j < 6; ++j) {
      int px = r.x0 - 1 + j;
      cx[j] = (px >= 1 && px + 1 < W) ? sign0(dv[j] - 2.0 * dv[j + 1] + dv[j + 2]) * exp(-0.5 * gx[j] * inv_c) * p.inv_nx
                                      : 0.0;
    }
    [[unroll]] for (int k = 0; k < 4; ++k) {
      float cy[3];
      [[unroll]] for (int t = 0; t < 3; ++t) {
        int py = r.y - 1 + t;
        cy[t] = (py >= 1 && py + 1 < H)
                    ? sign0(dr[t][k] - 2.0 * dr[t + 1][k] + dr[t + 2][k]) * exp(-0.5 * gy[t][k] * inv_c) * p.inv_ny
                    : 0.0;
      }
      out_v[k] = cx[k] - 2.0 * cx[k + 1] + cx[k + 2] + cy[0] - 2.0 * cy[1] + cy[2];
    }
  }
  const float g = dy[0];
  [[unroll]] for (int k = 0; k < 4; ++k) out_v[k] *= g;
  STORE4(dx, dx4, VEC, drow, r.x0, p.W, out_v, p.accumulate != 0u);
}
