// Body of grid_sample.comp (storage buffers) and grid_sample_texel.comp (SAMPLE_TEXEL: image and
// coordinates through uniform texel buffers).
// grid_sample (FLOW = false: binding 1 holds absolute coordinates [N,2,Ho,Wo]) and flow_warp
// (FLOW = true: binding 1 holds a flow [N,2,H,W], sampled at p + flow(p)) forward, general
// path: each invocation owns a run of R consecutive output pixels (flat over the plane), sets
// their taps up once and reads 4 taps per pixel and channel. R = 4 (lanes8 variant: a run per
// lane suits lavapipe's per-lane loads; one vec4 store per channel when Ho*Wo % 4 == 0) or,
// with PIX1, R = 1 (tiled and generic variants, GPUs: consecutive invocations own consecutive
// pixels, so coordinate loads, stores and, for smooth coordinates, the taps are coalesced).
// Same arithmetic per pixel either way.
// LIST = true: the fallback of the tiled path (grid_sample_tile.comp): invocation t < list[0]
// processes the L x RB block list[1 + t] that the tiled kernel could not take.
#ifndef GRID_SAMPLE_GLSL
#define GRID_SAMPLE_GLSL
#include "epc.glsl"
#include "sample.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const bool FLOW = false;
layout(constant_id = 1) const bool VALID = false;  // binding 3 receives the validity mask
layout(constant_id = 2) const bool VEC4 = false;   // Ho * Wo % 4 == 0 (LIST: Wo % 4 == 0)
layout(constant_id = 3) const bool LIST = false;
layout(constant_id = 4) const uint L = 16u;        // LIST: block width (multiple of 4)
layout(constant_id = 5) const uint RB = 2u;        // LIST: block height
layout(constant_id = 6) const bool PIX1 = false;   // one pixel per invocation (not with VEC4, LIST)
const uint R = PIX1 ? 1u : 4u;                     // pixels per run
#include "sample_inputs.glsl"  // image and coordinates; coordinates RGBA32F texels when VEC4
layout(std430, binding = 2) writeonly buffer Out { float o[]; };
layout(std430, binding = 2) writeonly buffer Out4 { vec4 o4[]; };
layout(std430, binding = 3) writeonly buffer Valid { float valid[]; };
layout(std430, binding = 4) readonly buffer List { uint list[]; };

// Pixels p0 .. p0+R-1 of image n, channels 0 .. nch-1 (nch = 0: nothing but the setup).
void process_run(uint n, uint p0, uint nch) {
  const uint P = pc.Ho * pc.Wo;
  vec4 cx, cy;
  if (VEC4) {
    cx = CRD4((n * 2u * P + p0) / 4u);
    cy = CRD4((n * 2u * P + P + p0) / 4u);
  } else {
    [[unroll]] for (uint k = 0u; k < R; ++k) {
      const uint p = min(p0 + k, P - 1u);
      cx[k] = CRD(n * 2u * P + p);
      cy[k] = CRD(n * 2u * P + P + p);
    }
  }
  Taps tp[4];
  [[unroll]] for (uint k = 0u; k < R; ++k) {
    float x = cx[k], y = cy[k];
    if (FLOW) {
      const uint p = p0 + k;
      x += float(p % pc.Wo);
      y += float(p / pc.Wo);
    }
    tp[k] = bilinear_taps(x, y);
  }
  if (VALID && !LIST && nch != 0u) {
    [[unroll]] for (uint k = 0u; k < R; ++k)
      if (p0 + k < P) valid[n * P + p0 + k] = tp[k].valid ? 1.0 : 0.0;
  }
  const uint hw = pc.H * pc.W;
  uint ib = n * pc.C * hw, ob = n * pc.C * P + p0;
  for (uint c = 0u; c < nch; ++c, ib += hw, ob += P) {
    vec4 v;
    [[unroll]] for (uint k = 0u; k < R; ++k) {
      const Taps q = tp[k];
      // Taps outside the image load offset 0 (always in range) and are then zeroed.
      const float l00 = IMG(ib + q.o00), l01 = IMG(ib + q.o01), l10 = IMG(ib + q.o10), l11 = IMG(ib + q.o11);
      const float t00 = q.m00 ? l00 : 0.0, t01 = q.m01 ? l01 : 0.0;
      const float t10 = q.m10 ? l10 : 0.0, t11 = q.m11 ? l11 : 0.0;
      v[k] = (1.0 - q.fy) * ((1.0 - q.fx) * t00 + q.fx * t01) + q.fy * ((1.0 - q.fx) * t10 + q.fx * t11);
    }
    if (VEC4) {
      o4[ob / 4u] = v;
    } else {
      [[unroll]] for (uint k = 0u; k < R; ++k)
        if (p0 + k < P) o[ob + k] = v[k];
    }
  }
}

void main() {
  const uint t = flat_invocation(EPC_LOCAL);
  if (!LIST) {
    if (t >= pc.N * pc.runs) return;
    process_run(t / pc.runs, (t % pc.runs) * R, pc.C);
    return;
  }
  if (t >= pc.N * pc.bx * pc.by) return;
  const bool busy = t < list[0];
  const uint blk = busy ? list[1u + t] : 0u;
  const uint n = blk / (pc.bx * pc.by), byi = (blk / pc.bx) % pc.by, bxi = blk % pc.bx;
  // Loops whose trip count is 0 for the idle invocations (cheaper on lavapipe than a branch,
  // which runs masked).
  const uint rows = busy ? RB : 0u;
  for (uint r = 0u; r < rows; ++r)
    for (uint j = 0u; j < L / 4u; ++j) {
      const uint y = byi * RB + r, x = bxi * L + 4u * j;
      const bool ok = y < pc.Ho && x < pc.Wo;
      process_run(n, ok ? y * pc.Wo + x : 0u, ok ? pc.C : 0u);
    }
}
#endif
