// Shared pieces of the HMP geometry kernels (hmp/geometry.hpp, hmp/visibility.hpp).
//
// Work split: every invocation owns GROUPS consecutive groups of 4 pixels of one [H*W] plane
// of one batch element (the plane index is flat, so a group may straddle two rows). Planes
// whose size H*W is a multiple of 4 are read and written as whole vec4s (every plane of every
// channel then starts 16 bytes into its binding); other sizes fall back to scalar accesses
// with indices clamped into the plane, and the lanes past the plane's end are masked. The
// C++ side (hmp::detail in hmp/geometry.hpp) uses the same GROUPS (specialization constant 0).
#ifndef GEOMETRY_GLSL
#define GEOMETRY_GLSL

#include "epc.glsl"

// Projection clamp and invalid-coordinate sentinel; keep equal to hmp::kMinProjectDepth and
// hmp::kInvalidCoord (hmp/geometry.hpp).
const float GEO_Z_MIN = 1e-3;
const float GEO_INVALID = -1.0e5;

bool geo_finite(float v) { return (floatBitsToUint(v) & 0x7f800000u) != 0x7f800000u; }
bvec4 geo_finite4(vec4 v) { return notEqual(floatBitsToUint(v) & uvec4(0x7f800000u), uvec4(0x7f800000u)); }
bool geo_isnan(float v) { return (floatBitsToUint(v) & 0x7fffffffu) > 0x7f800000u; }
float geo_nan() { return uintBitsToFloat(0x7fc00000u); }

// Intrinsics (fx, fy, cx, cy) are usable when all four are finite and fx, fy are non-zero.
bool geo_intrinsics_ok(vec4 k) { return all(geo_finite4(k)) && k.x != 0.0 && k.y != 0.0; }

// Batch element and first plane index of this invocation; false past the last chunk.
bool geo_chunk(uint inv, uint n, uint chunks, uint groups, out uint b, out uint first) {
  b = inv / chunks;
  first = (inv - b * chunks) * 4u * groups;
  return b < n;
}

// Plane indices i..i+3 clamped into the plane (scalar fall-back loads stay in bounds).
uvec4 geo_lanes(uint i, uint hw) { return min(uvec4(i) + uvec4(0u, 1u, 2u, 3u), uvec4(hw - 1u)); }
// Which of the 4 lanes of the group starting at i are inside the plane.
bvec4 geo_inside(uint i, uint hw) { return lessThan(uvec4(i) + uvec4(0u, 1u, 2u, 3u), uvec4(hw)); }

// Pixel centres (x, y) of plane indices i..i+3 of a plane of width w.
void geo_pixel_xy(uint i, uint w, out vec4 x, out vec4 y) {
  uvec4 idx = uvec4(i) + uvec4(0u, 1u, 2u, 3u);
  uvec4 row = idx / uvec4(w);
  x = vec4(idx - row * uvec4(w));
  y = vec4(row);
}

// Walks the pixel centres of consecutive groups of 4 plane indices with one integer division
// per invocation (vector integer division is scalarised on CPUs): geo_walk_xy must be called
// for the groups first, first + 4, first + 8, ... in order.
struct GeoWalk {
  uint c, r;
};
GeoWalk geo_walk_begin(uint first, uint w) {
  const uint r = first / w;
  return GeoWalk(first - r * w, r);
}
void geo_walk_xy(inout GeoWalk k, uint i, uint w, out vec4 x, out vec4 y) {
  if (w < 4u) {  // a group may wrap more than one row
    geo_pixel_xy(i, w, x, y);
    return;
  }
  const uvec4 c = uvec4(k.c) + uvec4(0u, 1u, 2u, 3u);
  const uvec4 wrap = uvec4(greaterThanEqual(c, uvec4(w)));
  x = vec4(c - wrap * w);
  y = vec4(uvec4(k.r) + wrap);
  k.c += 4u;
  if (k.c >= w) {
    k.c -= w;
    k.r += 1u;
  }
}

// Buffer B is declared twice at one binding: B[] (floats) and B4[] (vec4s). These macros
// expect `fast` (bool: plane size % 4 == 0), `hw` (plane size), `lane` (geo_lanes) and the
// group's first plane index `i` in scope; `base` is the float offset of the plane.
#define GEO_LOAD(dst, B, base) \
  if (fast) dst = B##4[((base) + i) >> 2u]; \
  else dst = vec4(B[(base) + lane.x], B[(base) + lane.y], B[(base) + lane.z], B[(base) + lane.w]);

#define GEO_STORE(B, base, v) \
  { \
    vec4 sv_ = (v); \
    if (fast) B##4[((base) + i) >> 2u] = sv_; \
    else { \
      B[(base) + i] = sv_.x; \
      if (i + 1u < hw) B[(base) + i + 1u] = sv_.y; \
      if (i + 2u < hw) B[(base) + i + 2u] = sv_.z; \
      if (i + 3u < hw) B[(base) + i + 3u] = sv_.w; \
    } \
  }

// B (=, or += when acc) v.
#define GEO_STORE_ACC(B, base, v, acc) \
  { \
    vec4 sa_ = (v); \
    if (acc) { \
      vec4 old_; \
      GEO_LOAD(old_, B, base) \
      sa_ += old_; \
    } \
    GEO_STORE(B, base, sa_) \
  }

#endif
