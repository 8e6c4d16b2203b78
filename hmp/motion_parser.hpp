#pragma once
// The holistic 3D motion parser (HMP, EPC sec. 3.1, eq. 1-2): from the depths of the target
// and a source view, the optical flows between them, the camera motion and the intrinsics,
// the 3-D motion of every target pixel split into the part the camera motion explains
// (background, M_b) and the rest (moving objects, M_d), and the visibility V of the target
// pixels in the source view. Definitions and the reading of eq. 1 vs eq. 2: docs/hmp.md.
#include "engine/graph.hpp"

namespace epc::hmp {

struct MotionParse {
  Tensor depth_s_warped;  // D_s(p + F_t->s(p))                          [N,1,H,W]
  Tensor points_t;        // X_t(p) = phi(p | D_t)                       [N,3,H,W]
  Tensor scene_flow;      // M(p) = phi(p + F | D_s(p + F)) - X_t(p)       [N,3,H,W] (eq. 2)
  Tensor background;      // M_b(p) = T_t->s X_t(p) - X_t(p)               [N,3,H,W]
  Tensor object;          // M_d(p) = M(p) - M_b(p): motion of the point in the world (eq. 1)
  Tensor visibility;      // V from the range map of F_s->t (no gradient)  [N,1,H,W]
};

// depth_t, depth_s [N,1,H,W]; flow_ts = F_t->s, flow_st = F_s->t [N,2,H,W] (pixels);
// transform_ts = T_t->s [N,4,4] (X_s = R X_t + t); intrinsics [N,4]. Gradients flow to every
// differentiable input that requires one (V carries none). An undefined flow_st leaves V
// undefined: inference, which does not output V, then needs only one flow direction.
MotionParse parse_motion(Graph& g, const Tensor& depth_t, const Tensor& depth_s, const Tensor& flow_ts,
                         const Tensor& flow_st, const Tensor& transform_ts, const Tensor& intrinsics);

// X' = R X + t for points [N,3,H,W] and T [N,4,4] (rows 0..2 used). Gradients for points and T.
Tensor transform_points(Graph& g, const Tensor& points, const Tensor& transform);

}  // namespace epc::hmp
