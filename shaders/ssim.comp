#version 450
#extension GL_GOOGLE_include_directive : require
// variant: texel
#extension GL_EXT_control_flow_attributes : require
// Forward of hmp::ssim_loss_map (MODE 0: the SSIM loss per channel, [N,C,H,W]) and of
// hmp::photometric_map (MODE 1: eq. 4 of the EPC paper per pixel, averaged over channels,
// [N,1,H,W]: mean_c(|x - y| + beta * ssim_loss)). See common/loss_ssim.glsl for the formula.
// Each invocation owns a block of SSIM_ROWS rows x 4 columns, the 4 columns as the components
// of a vec4: the SSIM_ROWS + 2 input rows are loaded once and their horizontal window sums
// added into the output rows that use them. With STORE it also writes the loss's
// sensitivities to the five window means (4 planes of N*C*H*W, see loss_ssim.glsl), from
// which ssim_bwd.comp forms the gradients without recomputing the windows.
// (On lavapipe loads dominate: see common/loss_common.glsl. Blocks of 8 rows took the
// forward from 124M to 75M x86 instructions per 4x3x128x416 call against 1 row, valgrind.)
#include "loss_common.glsl"
#include "loss_ssim.glsl"
layout(local_size_x = LOSS_LX, local_size_y = LOSS_LY) in;
layout(constant_id = 0) const uint MODE = 0;
layout(constant_id = 1) const bool STORE = false;
layout(constant_id = 2) const bool VEC = false;  // W % 4 == 0: rows are vec4-aligned
EPC_INPUT(0, x)
EPC_INPUT(1, y)
layout(std430, binding = 2) buffer O { float o[]; };
layout(std430, binding = 2) buffer O4 { vec4 o4[]; };
layout(std430, binding = 3) buffer S { float sens[]; };
layout(std430, binding = 3) buffer S4 { vec4 sens4[]; };
layout(push_constant) uniform P { uint N, C, H, W; float beta; } p;

#define STORE4V(BUF, BUF4, base, x0, v)                          \
  {                                                              \
    float t_[4] = float[4]((v).x, (v).y, (v).z, (v).w);          \
    STORE4(BUF, BUF4, VEC, base, x0, p.W, t_, false);            \
  }

void main() {
  PixelRun r;
  if (!pixel_block(p.H, p.W, SSIM_ROWS, r)) return;
  const uint HW = p.H * p.W, total = p.N * p.C * HW;
  const uint channels = MODE == 0u ? 1u : p.C;
  const float ninth = 1.0 / 9.0;
  vec4 acc[SSIM_ROWS];
  [[unroll]] for (int t = 0; t < SSIM_ROWS; ++t) acc[t] = vec4(0.0);
  for (uint c = 0u; c < channels; ++c) {
    const uint pl = MODE == 0u ? r.plane : r.plane * p.C + c;
    // Window sums of each output row: mu_x, mu_y, E[xx], E[yy], E[xy] (times 9).
    vec4 mx[SSIM_ROWS], my[SSIM_ROWS], mxx[SSIM_ROWS], myy[SSIM_ROWS], mxy[SSIM_ROWS], l1[SSIM_ROWS];
    [[unroll]] for (int t = 0; t < SSIM_ROWS + 2; ++t) {
      const uint base = pl * HW + uint(reflect_index(r.y - 1 + t, int(p.H))) * p.W;
      float a[6], b[6];
      LOAD6_REFLECT(x, x4, VEC, base, r.x0, p.W, a);
      LOAD6_REFLECT(y, y4, VEC, base, r.x0, p.W, b);
      const vec4 a0 = vec4(a[0], a[1], a[2], a[3]), a1 = vec4(a[1], a[2], a[3], a[4]), a2 = vec4(a[2], a[3], a[4], a[5]);
      const vec4 b0 = vec4(b[0], b[1], b[2], b[3]), b1 = vec4(b[1], b[2], b[3], b[4]), b2 = vec4(b[2], b[3], b[4], b[5]);
      const vec4 hx = a0 + a1 + a2, hy = b0 + b1 + b2;
      const vec4 hxx = a0 * a0 + a1 * a1 + a2 * a2, hyy = b0 * b0 + b1 * b1 + b2 * b2;
      const vec4 hxy = a0 * b0 + a1 * b1 + a2 * b2;
      // Input row t is window row t - ro of output row ro.
      [[unroll]] for (int ro = 0; ro < SSIM_ROWS; ++ro) {
        if (t == ro) {
          mx[ro] = hx; my[ro] = hy; mxx[ro] = hxx; myy[ro] = hyy; mxy[ro] = hxy;
        } else if (t == ro + 1 || t == ro + 2) {
          mx[ro] += hx; my[ro] += hy; mxx[ro] += hxx; myy[ro] += hyy; mxy[ro] += hxy;
        }
        if (t == ro + 1) l1[ro] = abs(a1 - b1);
      }
    }
    [[unroll]] for (int ro = 0; ro < SSIM_ROWS; ++ro) {
      const int yy = r.y + ro;
      vec4 s0, s1, s2, s3;
      const vec4 loss = ssim_pixel4(mx[ro] * ninth, my[ro] * ninth, mxx[ro] * ninth, myy[ro] * ninth, mxy[ro] * ninth, s0, s1,
                                    s2, s3);
      if (yy < int(p.H)) {  // (no break: loops with run-time exits are not unrolled)
        const uint base = pl * HW + uint(yy) * p.W;
        if (STORE) {
          STORE4V(sens, sens4, base, r.x0, s0);
          STORE4V(sens, sens4, total + base, r.x0, s1);
          STORE4V(sens, sens4, 2u * total + base, r.x0, s2);
          STORE4V(sens, sens4, 3u * total + base, r.x0, s3);
        }
        if (MODE == 0u) STORE4V(o, o4, base, r.x0, loss);
      }
      if (MODE == 1u) acc[ro] += l1[ro] + p.beta * loss;
    }
  }
  if (MODE == 1u) {
    const float inv_c = 1.0 / float(p.C);
    [[unroll]] for (int ro = 0; ro < SSIM_ROWS; ++ro)
      if (r.y + ro < int(p.H)) STORE4V(o, o4, r.plane * HW + uint(r.y + ro) * p.W, r.x0, acc[ro] * inv_c);
  }
}
