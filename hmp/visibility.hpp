#pragma once
// Visibility (occlusion) mask from the range map of Wang et al. 2018, "Occlusion Aware
// Unsupervised Learning of Optical Flow": every pixel p of view s splats weight 1 to
// p + F_s->t(p) in view t, split bilinearly over the four pixel centres around it; the range
// map is the accumulated weight and V = clamp(range, 0, 1). A pixel of view t that no source
// pixel reaches is occluded in s (V = 0).
#include <cstdint>

#include "engine/graph.hpp"

namespace epc::hmp {

// Fixed-point scale of the splat: weights are integers in units of 2^-16 (see
// shaders/visibility_splat.comp). Every source pixel adds exactly kVisibilityScale in total;
// each tap's weight is within 3 * 2^-17 of the exact bilinear weight, so V is within
// k * 2^-15 of clamp(exact range, 0, 1) at a pixel reached by k taps, and exactly 1 (0)
// wherever the exact range is >= 1 + k * 2^-15 (no tap arrives). Bitwise deterministic.
constexpr uint32_t kVisibilityScale = 1u << 16;

// flow_s_to_t [N,2,H,W] -> V [N,1,H,W] in view t. No gradient (V is a constant mask).
// Non-finite flow vectors splat nothing; taps outside the image are dropped.
Tensor visibility(Graph& g, const Tensor& flow_s_to_t);

// Forward-backward consistency of a flow pair (Meister et al. 2018, "UnFlow"): C(p) = 1 where
// |F_t->s(p) + F_s->t(p + F_t->s(p))|^2 < alpha1 (|F_t->s(p)|^2 + |F_s->t(p + F_t->s(p))|^2) + alpha2,
// else 0 ([N,1,H,W] in view t; the backward flow is sampled bilinearly, zero outside the
// image). A mask of pixels whose correspondence the two flows agree on; no gradient. alpha2 > 0.
Tensor flow_consistency(Graph& g, const Tensor& flow_t_to_s, const Tensor& flow_s_to_t, float alpha1 = 0.01f,
                        float alpha2 = 0.5f);

}  // namespace epc::hmp
