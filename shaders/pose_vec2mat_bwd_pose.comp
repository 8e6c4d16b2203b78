#version 450
#extension GL_GOOGLE_include_directive : require
// d pose (=, or += when accumulate) from dT [N,4,4]: d t_i = dT[i][3]; d angle_a =
// sum_ij dT[i][j] dR_ij / d angle_a for an angle inside [-pi, pi], 0 for one clipped (the
// clip's gradient, as tf.clip_by_value's); all six zero when an angle is NaN. The bottom row
// of T is constant.
#include "geometry.glsl"
#include "geometry_pose.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(std430, binding = 0) readonly buffer V { float v[]; };
layout(std430, binding = 1) readonly buffer DT { float dt[]; };
layout(std430, binding = 2) buffer DV { float dv[]; };
layout(push_constant) uniform Push { uint n, accumulate; } p;
void main() {
  const uint b = flat_invocation(EPC_LOCAL);
  if (b >= p.n) return;
  const uint o = b * 16u, q = b * 6u;
  const float ax = v[q + 3u], ay = v[q + 4u], az = v[q + 5u];
  float Dx[9], Dy[9], Dz[9];
  pose_rotation_derivatives(pose_clip(ax), pose_clip(ay), pose_clip(az), Dx, Dy, Dz);
  float g[6];
  float sx = 0.0, sy = 0.0, sz = 0.0;
  for (uint r = 0u; r < 3u; ++r) {
    g[r] = dt[o + 4u * r + 3u];
    for (uint c = 0u; c < 3u; ++c) {
      const float d = dt[o + 4u * r + c];
      sx += d * Dx[3u * r + c];
      sy += d * Dy[3u * r + c];
      sz += d * Dz[3u * r + c];
    }
  }
  g[3] = pose_clip_passes(ax) ? sx : 0.0;
  g[4] = pose_clip_passes(ay) ? sy : 0.0;
  g[5] = pose_clip_passes(az) ? sz : 0.0;
  // A NaN angle (T has NaN entries): no gradient for this batch element's pose at all.
  if (geo_isnan(ax) || geo_isnan(ay) || geo_isnan(az))
    for (uint j = 0u; j < 6u; ++j) g[j] = 0.0;
  for (uint j = 0u; j < 6u; ++j) dv[q + j] = p.accumulate != 0u ? dv[q + j] + g[j] : g[j];
}
