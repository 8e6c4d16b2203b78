// Body of grid_sample_bwd_coords.comp (storage buffers) and grid_sample_bwd_coords_texel.comp
// (SAMPLE_TEXEL: image and coordinates through R32F uniform texel buffers, a SIMD gather per tap
// on lavapipe where a storage-buffer load is a loop over the lanes; the same arithmetic).
// Gradient of grid_sample / flow_warp with respect to the coordinates (or the flow, which
// enters as p + flow): d out/d x = (1-fy) (t01 - t00) + fy (t11 - t10),
// d out/d y = (1-fx) (t10 - t00) + fx (t11 - t01), summed over channels in order. Local to
// each output pixel, so deterministic. Non-finite coordinates get 0 (all taps outside).
#ifndef GRID_SAMPLE_BWD_COORDS_GLSL
#define GRID_SAMPLE_BWD_COORDS_GLSL
#include "epc.glsl"
#include "sample.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const bool FLOW = false;
layout(constant_id = 1) const bool VEC4 = false;  // Ho * Wo % 4 == 0
// LIST = true: the fallback of the tiled path (grid_sample_tile.comp, BWD): invocation
// t < list[0] processes the L x RB block list[1 + t] that the tiled kernel could not take.
layout(constant_id = 2) const bool LIST = false;
layout(constant_id = 3) const uint L = 16u;
layout(constant_id = 4) const uint RB = 2u;
// PIX1: one pixel per invocation (tiled and generic variants: coalesced on GPUs), else runs of
// 4 (lanes8; see common/grid_sample.glsl). Same arithmetic per pixel.
layout(constant_id = 5) const bool PIX1 = false;
const uint R = PIX1 ? 1u : 4u;
#include "sample_inputs.glsl"  // image and coordinates (R32F texels)
layout(std430, binding = 2) readonly buffer DY { float dy[]; };
layout(std430, binding = 2) readonly buffer DY4 { vec4 dy4[]; };
layout(std430, binding = 3) buffer DC { float dc[]; };
layout(std430, binding = 4) readonly buffer List { uint list[]; };

// Pixels p0 .. p0+R-1 of image n over nch channels; live: store the result.
void process_run(uint n, uint p0, uint nch, bool live) {
  const uint P = pc.Ho * pc.Wo;
  Taps tp[4];
  [[unroll]] for (uint k = 0u; k < R; ++k) {
    const uint p = min(p0 + k, P - 1u);
    float x = CRD(n * 2u * P + p), y = CRD(n * 2u * P + P + p);
    if (FLOW) {
      x += float(p % pc.Wo);
      y += float(p / pc.Wo);
    }
    tp[k] = bilinear_taps(x, y);
  }
  vec4 gx = vec4(0.0), gy = vec4(0.0);
  const uint hw = pc.H * pc.W;
  uint ib = n * pc.C * hw, ob = n * pc.C * P + p0;
  for (uint c = 0u; c < nch; ++c, ib += hw, ob += P) {
    vec4 d;
    if (VEC4) {
      d = dy4[ob / 4u];
    } else {
      [[unroll]] for (uint k = 0u; k < R; ++k) d[k] = dy[min(ob + k, ob - p0 + P - 1u)];
    }
    [[unroll]] for (uint k = 0u; k < R; ++k) {
      const Taps q = tp[k];
      const float l00 = IMG(ib + q.o00), l01 = IMG(ib + q.o01), l10 = IMG(ib + q.o10), l11 = IMG(ib + q.o11);
      const float t00 = q.m00 ? l00 : 0.0, t01 = q.m01 ? l01 : 0.0;
      const float t10 = q.m10 ? l10 : 0.0, t11 = q.m11 ? l11 : 0.0;
      gx[k] += d[k] * ((1.0 - q.fy) * (t01 - t00) + q.fy * (t11 - t10));
      gy[k] += d[k] * ((1.0 - q.fx) * (t10 - t00) + q.fx * (t11 - t01));
    }
  }
  if (!live) return;
  [[unroll]] for (uint k = 0u; k < R; ++k) {
    const uint p = p0 + k;
    if (p >= P) break;
    const uint ix = n * 2u * P + p, iy = ix + P;
    dc[ix] = pc.accumulate != 0u ? dc[ix] + gx[k] : gx[k];
    dc[iy] = pc.accumulate != 0u ? dc[iy] + gy[k] : gy[k];
  }
}

void main() {
  const uint t = flat_invocation(EPC_LOCAL);
  if (!LIST) {
    if (t >= pc.N * pc.runs) return;
    process_run(t / pc.runs, (t % pc.runs) * R, pc.C, true);
    return;
  }
  if (t >= pc.N * pc.bx * pc.by) return;
  const bool busy = t < list[0];
  const uint blk = busy ? list[1u + t] : 0u;
  const uint n = blk / (pc.bx * pc.by), byi = (blk / pc.bx) % pc.by, bxi = blk % pc.bx;
  const uint rows = busy ? RB : 0u;  // (see grid_sample.comp)
  for (uint r = 0u; r < rows; ++r)
    for (uint j = 0u; j < L / 4u; ++j) {
      const uint y = byi * RB + r, x = bxi * L + 4u * j;
      const bool ok = y < pc.Ho && x < pc.Wo;
      process_run(n, ok ? y * pc.Wo + x : 0u, ok ? pc.C : 0u, ok);
    }
}
#endif
