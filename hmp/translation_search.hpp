#pragma once
// The camera's speed from the rigid warp's photometric error: MotionNet gets the direction of
// its translation right (within 3 deg on the held-out synthetic pairs) but regresses the length
// to its mean (0.5-1.8x the true one), while the warp's error has its minimum at the true
// length in every pair (docs/experiments.md, "Third round"). This scan picks the length.
#include "engine/graph.hpp"

namespace epc::hmp {

// pose6 [N,6] (tx, ty, tz, rx, ry, rz; pose_vec2mat's layout) with its translation scaled, per
// batch element, by the s of `candidates` geometric steps over [1/2, 2] (1 among them when the
// count is odd) whose rigid warp of image_s by (depth_t, T(s)) has the smallest mean L1 error
// against image_t, over the pixels every candidate's warp keeps inside image_s. The argmin is
// softened over candidates within about 1 % of the best error. s gets no gradient; the pose keeps
// its gradient, scaled by s. candidates < 2 returns pose6.
// image_t, image_s [N,3,H,W], depth_t [N,1,H,W], intrinsics [N,4].
Tensor search_translation_scale(Graph& g, const Tensor& image_t, const Tensor& image_s, const Tensor& depth_t,
                                const Tensor& pose6, const Tensor& intrinsics, int candidates);

// The scale of candidate k of `candidates` (the same grid as above).
float translation_candidate(int k, int candidates);

}  // namespace epc::hmp
