// Body of the projective-warp kernels: project.comp / project_bwd.comp (from 3-D points) and
// rigid_flow.comp / rigid_flow_bwd.comp (from depth, back-projection fused in). The including
// shader defines GEO_FROM_DEPTH (0: source binding holds points [N,3,H,W]; 1: depth
// [N,1,H,W]) and GEO_BACKWARD (0 / 1).
//
// Forward: X_s = R X + t (T [N,4,4] row-major), z = max(Z_s, GEO_Z_MIN),
//   u = fx X_s / z + cx, v = fy Y_s / z + cy  -> [N,2,H,W] (with FLOW: minus the pixel grid).
// A pixel whose X_s, Y_s, Z_s, u or v is not finite, or whose batch element has degenerate
// intrinsics (fx or fy zero, any entry non-finite), gets u = v = GEO_INVALID (flow:
// GEO_INVALID - x, GEO_INVALID - y, so that p + flow is the sentinel) and zero gradients.
// The clamp's gradient w.r.t. Z_s is zero where Z_s < GEO_Z_MIN.
//
// Backward (one pass for both inputs; specialization constants WANT_SRC / WANT_T pick what it
// writes): the source gradient per pixel, and 12 partial sums of dT (rows 0..2; dR_ij =
// sum g_i X_j, dt_i = sum g_i, g = d(loss)/d X_s) per invocation into a [N, chunks, 12]
// buffer that project_bwd_reduce.comp sums in a fixed order.
#include "geometry.glsl"

layout(local_size_x = EPC_LOCAL) in;
layout(constant_id = 0) const uint GROUPS = 4;

layout(std430, binding = 0) readonly buffer S { float src[]; };
layout(std430, binding = 0) readonly buffer S4 { vec4 src4[]; };
layout(std430, binding = 1) readonly buffer T { vec4 tr4[]; };  // rows of [N,4,4]
layout(std430, binding = 2) readonly buffer K { vec4 kin[]; };

#if GEO_BACKWARD
layout(constant_id = 1) const bool WANT_SRC = true;
layout(constant_id = 2) const bool WANT_T = true;
layout(std430, binding = 3) readonly buffer DY { float dy[]; };
layout(std430, binding = 3) readonly buffer DY4 { vec4 dy4[]; };
layout(std430, binding = 4) buffer DS { float ds[]; };
layout(std430, binding = 4) buffer DS4 { vec4 ds4[]; };
layout(std430, binding = 5) writeonly buffer PART { float part[]; };
layout(push_constant) uniform Push { uint n, w, hw, chunks, accumulate; } p;
#else
layout(constant_id = 1) const bool FLOW = false;
layout(std430, binding = 3) writeonly buffer O { float o[]; };
layout(std430, binding = 3) writeonly buffer O4 { vec4 o4[]; };
layout(push_constant) uniform Push { uint n, w, hw, chunks; } p;
#endif

bvec4 geo_and(bvec4 a, bvec4 b) { return bvec4(uvec4(a) & uvec4(b)); }

void main() {
  const uint inv = flat_invocation(EPC_LOCAL);
  uint b, first;
  if (!geo_chunk(inv, p.n, p.chunks, GROUPS, b, first)) return;
  const uint hw = p.hw;
  const bool fast = (hw & 3u) == 0u;
  const vec4 kk = kin[b];
  const bool kok = geo_intrinsics_ok(kk);
  const float ifx = 1.0 / kk.x, ify = 1.0 / kk.y;
  // Rows of [R | t].
  const vec4 r0 = tr4[4u * b], r1 = tr4[4u * b + 1u], r2 = tr4[4u * b + 2u];
#if GEO_FROM_DEPTH
  const uint sbase = b * hw;
#else
  const uint sbase = b * 3u * hw;
#endif
#if GEO_BACKWARD
  // Per-invocation partial sums of dT (scalars: 12 vec4 accumulators would not fit the
  // registers of an 8-lane CPU SIMD lane group).
  float sums[12];
  [[unroll]] for (uint j = 0u; j < 12u; ++j) sums[j] = 0.0;
#endif
#if GEO_FROM_DEPTH
  GeoWalk walk = geo_walk_begin(first, p.w);
#endif
  [[unroll]] for (uint g = 0u; g < GROUPS; ++g) {
    const uint i = first + 4u * g;
    if (i >= hw) break;
    const uvec4 lane = geo_lanes(i, hw);
    vec4 X, Y, Z;
#if GEO_FROM_DEPTH
    vec4 x, y;
    geo_walk_xy(walk, i, p.w, x, y);
    const vec4 rx = (x - kk.z) * ifx, ry = (y - kk.w) * ify;
    GEO_LOAD(Z, src, sbase)
    X = Z * rx;
    Y = Z * ry;
#else
    GEO_LOAD(X, src, sbase)
    GEO_LOAD(Y, src, sbase + hw)
    GEO_LOAD(Z, src, sbase + 2u * hw)
#endif
    const vec4 xs = r0.x * X + r0.y * Y + r0.z * Z + r0.w;
    const vec4 ys = r1.x * X + r1.y * Y + r1.z * Z + r1.w;
    const vec4 zs = r2.x * X + r2.y * Y + r2.z * Z + r2.w;
    const vec4 zc = max(zs, vec4(GEO_Z_MIN));
    const vec4 iz = 1.0 / zc;
    const vec4 u = kk.x * xs * iz + kk.z, v = kk.y * ys * iz + kk.w;
    bvec4 ok = geo_and(geo_and(geo_finite4(xs), geo_finite4(ys)),
                       geo_and(geo_finite4(zs), geo_and(geo_finite4(u), geo_finite4(v))));
    ok = geo_and(ok, bvec4(kok));
#if GEO_BACKWARD
    ok = geo_and(ok, geo_inside(i, hw));
    const uint dbase = b * 2u * hw;
    vec4 gu, gv;
    GEO_LOAD(gu, dy, dbase)
    GEO_LOAD(gv, dy, dbase + hw)
    const vec4 zero = vec4(0.0);
    const vec4 gx = mix(zero, gu * kk.x * iz, ok);
    const vec4 gy = mix(zero, gv * kk.y * iz, ok);
    const vec4 gz = mix(zero, -(gx * xs + gy * ys) * iz, geo_and(ok, greaterThanEqual(zs, vec4(GEO_Z_MIN))));
    if (WANT_SRC) {
      // d X = R^T g.
      const vec4 dX = r0.x * gx + r1.x * gy + r2.x * gz;
      const vec4 dY = r0.y * gx + r1.y * gy + r2.y * gz;
      const vec4 dZ = r0.z * gx + r1.z * gy + r2.z * gz;
#if GEO_FROM_DEPTH
      GEO_STORE_ACC(ds, sbase, mix(zero, dX * rx + dY * ry + dZ, ok), p.accumulate != 0u)
#else
      GEO_STORE_ACC(ds, sbase, mix(zero, dX, ok), p.accumulate != 0u)
      GEO_STORE_ACC(ds, sbase + hw, mix(zero, dY, ok), p.accumulate != 0u)
      GEO_STORE_ACC(ds, sbase + 2u * hw, mix(zero, dZ, ok), p.accumulate != 0u)
#endif
    }
    if (WANT_T) {
      const vec4 Xm = mix(zero, X, ok), Ym = mix(zero, Y, ok), Zm = mix(zero, Z, ok);
      const vec4 one = vec4(1.0);
      sums[0] += dot(gx, Xm); sums[1] += dot(gx, Ym); sums[2] += dot(gx, Zm);  sums[3] += dot(gx, one);
      sums[4] += dot(gy, Xm); sums[5] += dot(gy, Ym); sums[6] += dot(gy, Zm);  sums[7] += dot(gy, one);
      sums[8] += dot(gz, Xm); sums[9] += dot(gz, Ym); sums[10] += dot(gz, Zm); sums[11] += dot(gz, one);
    }
#else
    vec4 uo = mix(vec4(GEO_INVALID), u, ok), vo = mix(vec4(GEO_INVALID), v, ok);
#if GEO_FROM_DEPTH
    if (FLOW) {
      uo -= x;
      vo -= y;
    }
#endif
    const uint obase = b * 2u * hw;
    GEO_STORE(o, obase, uo)
    GEO_STORE(o, obase + hw, vo)
#endif
  }
#if GEO_BACKWARD
  if (WANT_T) {
    const uint pbase = inv * 12u;  // == (b * chunks + chunk) * 12
    [[unroll]] for (uint j = 0u; j < 12u; ++j) part[pbase + j] = sums[j];
  }
#endif
}
