// grid_sample / flow_warp forward, tiled path (body of grid_sample_tile.comp, storage-buffer
// loads, and grid_sample_tile_texel.comp, TILE_TEXEL: image and coordinates through RGBA32F
// uniform texel buffers) (image width and output width multiples of 4).
// Each invocation owns a block of RB rows x L columns of output pixels. When the block's taps
// fit a window of RB + 2 image rows (every pixel's top tap row within RB of the block's
// lowest) and, in every row of the block, pixel k's left tap column is k + b or k + b + 1 for
// one b (a flow that changes by less than a pixel across the block: the common case), the
// window is read once per channel as vec4s (about 3 loaded floats per output instead of 4
// gathered taps, and on lavapipe a vec4 load costs about as much as one scalar load per
// lane), and every tap is picked from it with selects. Out-of-image window parts read 0,
// exactly as the taps do in the general path. Blocks that do not fit (strong flow gradients,
// occlusion boundaries, non-finite coordinates) are appended to a list that the general
// kernel (grid_sample.comp, LIST) then processes; the order of the list does not matter,
// each block is written by exactly one kernel. The validity mask is written here for all.
// Pixels whose four taps all lie outside the image (samples pushed out of the image, clamped
// coordinates at the borders) read exactly 0 (and pass on zero gradient) on either path; they
// get 0 here without constraining the window, so border blocks stay on the tiled path.
// BWD = true: the same blocks and window for the coordinate (flow) gradient: binding 2 holds
// dy, binding 3 receives d/d(coords) (the formulas and the channel order of
// grid_sample_bwd_coords.comp, whose LIST mode takes the blocks that do not fit).
#ifndef GRID_SAMPLE_TILE_GLSL
#define GRID_SAMPLE_TILE_GLSL
#include "epc.glsl"
#include "sample.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const bool FLOW = false;
layout(constant_id = 1) const bool VALID = false;
layout(constant_id = 2) const uint L = 16u;   // block width (multiple of 4)
layout(constant_id = 3) const uint RB = 2u;   // block height
layout(constant_id = 4) const bool BWD = false;
const uint NP = RB * L;            // pixels per block
const uint WR = RB + 2u;           // window rows
const uint NS = L + 2u;            // window columns used after the alignment shift
const uint NW = (L + 5u + 3u) / 4u;  // window vec4s per row (shift <= 3, columns <= L + 4)
#ifdef TILE_TEXEL
layout(binding = 0) uniform samplerBuffer img_t;  // RGBA32F view
layout(binding = 1) uniform samplerBuffer crd_t;  // RGBA32F view
#define IMG4(i) texelFetch(img_t, int(i))
#define CRD4(i) texelFetch(crd_t, int(i))
#else
layout(std430, binding = 0) readonly buffer Img4 { vec4 img4[]; };
layout(std430, binding = 1) readonly buffer Crd4 { vec4 crd4[]; };
#define IMG4(i) img4[i]
#define CRD4(i) crd4[i]
#endif
layout(std430, binding = 2) buffer Out4 { vec4 o4[]; };        // BWD: dy (read)
layout(std430, binding = 3) buffer Valid4 { vec4 valid4[]; };  // BWD: d/d(coords)
layout(std430, binding = 4) buffer List { uint list[]; };

void main() {
  const uint t = flat_invocation(EPC_LOCAL);
  if (t >= pc.N * pc.bx * pc.by) return;
  const uint n = t / (pc.bx * pc.by), byi = (t / pc.bx) % pc.by, bxi = t % pc.bx;
  const uint x0b = bxi * L, y0b = byi * RB;
  const uint P = pc.Ho * pc.Wo;

  float fx[NP], fy[NP];
  int tx[NP], ty[NP];  // left tap column - k, top tap row
  bool pres[NP];       // inside the output and not a zero pixel: constrains the window
  bool zero[NP];       // all four taps outside the image: the sample is exactly 0
  bool allfin = true, any = false;
  int R0 = 0x7fffffff, b = 0x7fffffff;
  [[unroll]] for (uint r = 0u; r < RB; ++r) {
    const uint y = y0b + r;
    const uint yc = min(y, pc.Ho - 1u);
    [[unroll]] for (uint j = 0u; j < L / 4u; ++j) {
      const uint x = x0b + 4u * j;
      const bool ok = y < pc.Ho && x < pc.Wo;
      const uint off = yc * pc.Wo + min(x, pc.Wo - 4u);
      const vec4 cx = CRD4((n * 2u * P + off) / 4u), cy = CRD4((n * 2u * P + P + off) / 4u);
      vec4 vv;
      [[unroll]] for (uint e = 0u; e < 4u; ++e) {
        const uint i = r * L + 4u * j + e;
        float px = cx[e], py = cy[e];
        if (FLOW) {
          px += float(x + e);
          py += float(y);
        }
        const Taps q = bilinear_taps(px, py);
        fx[i] = q.fx;
        fy[i] = q.fy;
        tx[i] = q.x0 - int(4u * j + e);
        ty[i] = q.y0;
        zero[i] = !(q.m00 || q.m01 || q.m10 || q.m11);
        pres[i] = ok && !zero[i];
        vv[e] = q.valid ? 1.0 : 0.0;
        if (ok) {
          allfin = allfin && q.finite;
          any = true;
        }
        if (pres[i]) {
          R0 = min(R0, q.y0);
          b = min(b, tx[i]);
        }
      }
      if (VALID && ok) valid4[(n * P + y * pc.Wo + x) / 4u] = vv;
    }
  }
  if (R0 == 0x7fffffff) R0 = b = 0;  // only zero pixels: any window (it is not used)
  bool fast = any && allfin;
  [[unroll]] for (uint i = 0u; i < NP; ++i)
    if (pres[i]) fast = fast && ty[i] - R0 <= int(RB) && tx[i] - b <= 1;
  if (any && !fast) {
    const uint slot = atomicAdd(list[0], 1u);
    list[1u + slot] = t;
  }

  // Window: image rows R0 .. R0 + RB + 1, columns xs .. xs + 4 NW - 1 (xs = b rounded down to
  // a multiple of 4; s = b - xs).
  const int xs = b & ~3, s = b - xs;
  uint woff[WR * NW];
  bool wok[WR * NW];
  [[unroll]] for (uint w = 0u; w < WR; ++w)
    [[unroll]] for (uint j = 0u; j < NW; ++j) {
      const int iy = R0 + int(w), ix = xs + int(4u * j);
      const bool ok = fast && iy >= 0 && iy < int(pc.H) && ix >= 0 && ix < int(pc.W);
      wok[w * NW + j] = ok;
      woff[w * NW + j] = ok ? uint(iy * int(pc.W) + ix) : 0u;
    }
  uint rsel[NP];
  bool esel[NP];
  [[unroll]] for (uint i = 0u; i < NP; ++i) {
    rsel[i] = uint(clamp(ty[i] - R0, 0, int(RB)));
    esel[i] = tx[i] - b >= 1;
  }

  float gxa[NP], gya[NP];  // BWD: coordinate gradients
  [[unroll]] for (uint i = 0u; i < NP; ++i) gxa[i] = gya[i] = 0.0;
  const uint hw = pc.H * pc.W;
  const uint nch = fast ? pc.C : 0u;
  uint ib = n * pc.C * hw, ob = n * pc.C * P;
  for (uint c = 0u; c < nch; ++c, ib += hw, ob += P) {
    vec4 win[WR * NW];
    [[unroll]] for (uint q = 0u; q < WR * NW; ++q) {
      const vec4 v = IMG4((ib + woff[q]) / 4u);
      win[q] = wok[q] ? v : vec4(0.0);
    }
    // Shift each window row left by s (0..3): sh[w][i] = window column s + i.
    float sh[WR * NS];
    [[unroll]] for (uint w = 0u; w < WR; ++w)
      [[unroll]] for (uint i = 0u; i < NS; ++i) {
        float v = win[w * NW + i / 4u][i % 4u];
        [[unroll]] for (uint d = 1u; d < 4u; ++d)
          if (s == int(d)) v = win[w * NW + (i + d) / 4u][(i + d) % 4u];
        sh[w * NS + i] = v;
      }
    [[unroll]] for (uint r = 0u; r < RB; ++r) {
      if (y0b + r >= pc.Ho) continue;
      [[unroll]] for (uint j = 0u; j < L / 4u; ++j) {
        vec4 out4, d4 = vec4(0.0);
        if (BWD) {
          const bool inside = x0b + 4u * j < pc.Wo;
          const vec4 v = o4[(ob + (y0b + r) * pc.Wo + min(x0b + 4u * j, pc.Wo - 4u)) / 4u];
          d4 = inside ? v : vec4(0.0);
        }
        [[unroll]] for (uint e = 0u; e < 4u; ++e) {
          const uint k = 4u * j + e, i = r * L + k;
          // Rows rsel (top) and rsel + 1 (bottom), columns k, k+1, k+2 of the shifted window.
          float top[3], bot[3];
          [[unroll]] for (uint m = 0u; m < 3u; ++m) {
            top[m] = sh[k + m];
            bot[m] = sh[NS + k + m];
            [[unroll]] for (uint w = 1u; w <= RB; ++w)
              if (rsel[i] == w) {
                top[m] = sh[w * NS + k + m];
                bot[m] = sh[(w + 1u) * NS + k + m];
              }
          }
          const float t00 = esel[i] ? top[1] : top[0], t01 = esel[i] ? top[2] : top[1];
          const float t10 = esel[i] ? bot[1] : bot[0], t11 = esel[i] ? bot[2] : bot[1];
          if (BWD) {
            const float gx = d4[e] * ((1.0 - fy[i]) * (t01 - t00) + fy[i] * (t11 - t10));
            const float gy = d4[e] * ((1.0 - fx[i]) * (t10 - t00) + fx[i] * (t11 - t01));
            gxa[i] += zero[i] ? 0.0 : gx;
            gya[i] += zero[i] ? 0.0 : gy;
          } else {
            const float v = (1.0 - fy[i]) * ((1.0 - fx[i]) * t00 + fx[i] * t01) + fy[i] * ((1.0 - fx[i]) * t10 + fx[i] * t11);
            out4[e] = zero[i] ? 0.0 : v;
          }
        }
        if (!BWD && x0b + 4u * j < pc.Wo) o4[(ob + (y0b + r) * pc.Wo + x0b + 4u * j) / 4u] = out4;
      }
    }
  }
  if (BWD && fast) {
    [[unroll]] for (uint r = 0u; r < RB; ++r)
      [[unroll]] for (uint j = 0u; j < L / 4u; ++j) {
        const uint y = y0b + r, x = x0b + 4u * j;
        if (y >= pc.Ho || x >= pc.Wo) continue;
        const uint kx = (n * 2u * P + y * pc.Wo + x) / 4u, ky = kx + P / 4u;
        vec4 gx4, gy4;
        [[unroll]] for (uint e = 0u; e < 4u; ++e) {
          gx4[e] = gxa[r * L + 4u * j + e];
          gy4[e] = gya[r * L + 4u * j + e];
        }
        valid4[kx] = pc.accumulate != 0u ? valid4[kx] + gx4 : gx4;
        valid4[ky] = pc.accumulate != 0u ? valid4[ky] + gy4 : gy4;
      }
  }
}
#endif
