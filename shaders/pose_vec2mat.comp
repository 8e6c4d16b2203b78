#version 450
#extension GL_GOOGLE_include_directive : require
// 6-DoF pose (tx, ty, tz, rx, ry, rz) -> row-major SE(3) [N,4,4], SfMLearner's pose_vec2mat:
// t = (tx, ty, tz); R = Rx(rx) Ry(ry) Rz(rz) (euler2mat(z, y, x) = xmat @ ymat @ zmat), each
// angle first clipped to [-pi, pi] as SfMLearner does (NaN angles stay NaN), with
//   Rx = [1 0 0; 0 cx -sx; 0 sx cx], Ry = [cy 0 sy; 0 1 0; -sy 0 cy], Rz = [cz -sz 0; sz cz 0; 0 0 1].
// One invocation per batch element.
#include "geometry.glsl"
#include "geometry_pose.glsl"
layout(local_size_x = EPC_LOCAL) in;
layout(std430, binding = 0) readonly buffer V { float v[]; };
layout(std430, binding = 1) writeonly buffer T { float t[]; };
layout(push_constant) uniform Push { uint n; } p;
void main() {
  const uint b = flat_invocation(EPC_LOCAL);
  if (b >= p.n) return;
  const uint o = b * 16u, q = b * 6u;
  float R[9];
  pose_rotation(pose_clip(v[q + 3u]), pose_clip(v[q + 4u]), pose_clip(v[q + 5u]), R);
  for (uint r = 0u; r < 3u; ++r) {
    t[o + 4u * r + 0u] = R[3u * r + 0u];
    t[o + 4u * r + 1u] = R[3u * r + 1u];
    t[o + 4u * r + 2u] = R[3u * r + 2u];
    t[o + 4u * r + 3u] = v[q + r];
  }
  t[o + 12u] = 0.0;
  t[o + 13u] = 0.0;
  t[o + 14u] = 0.0;
  t[o + 15u] = 1.0;
}
