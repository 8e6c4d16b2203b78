#include "hmp/translation_search.hpp"

#include <cmath>

#include "engine/ops/concat.hpp"
#include "engine/ops/elementwise.hpp"
#include "engine/ops/reduce.hpp"
#include "hmp/geometry.hpp"
#include "hmp/photometric.hpp"

namespace epc::hmp {

float translation_candidate(int k, int candidates) {
  return float(std::exp2(-1.0 + 2.0 * k / double(candidates - 1)));
}

Tensor search_translation_scale(Graph& g, const Tensor& image_t, const Tensor& image_s, const Tensor& depth_t,
                                const Tensor& pose6, const Tensor& intrinsics, int candidates) {
  using namespace ops;
  if (candidates < 2) return pose6;
  const int64_t N = pose6.shape()[0];
  const Tensor pose = reshape(g, pose6, Shape{N, 6, 1, 1});
  const Tensor t = slice_channels(g, pose, 0, 3), r = slice_channels(g, pose, 3, 3);
  // The scan itself is a constant of the step: nothing in it records a backward pass.
  const Tensor t0 = stop_gradient(g, t), r0 = stop_gradient(g, r), d0 = stop_gradient(g, depth_t);
  const Tensor it = stop_gradient(g, image_t), is = stop_gradient(g, image_s);
  std::vector<Tensor> errors;
  Tensor inside;
  for (int k = 0; k < candidates; ++k) {
    const Tensor tk = scale(g, t0, translation_candidate(k, candidates));
    const Tensor T = pose_vec2mat(g, reshape(g, concat_channels(g, {tk, r0}), Shape{N, 6}));
    Tensor valid;
    errors.push_back(photometric_map(g, it, inverse_warp(g, is, d0, T, intrinsics, &valid), 0.0f));
    inside = k == 0 ? valid : mul(g, inside, valid);
  }
  // Mean error of each candidate over the common pixels, [N,1,1,1] (the common count divides
  // every candidate alike, so the sums compare).
  std::vector<Tensor> e;
  Tensor best;
  for (const Tensor& m : errors) {
    e.push_back(affine(g, mean_spatial(g, mul(g, m, inside)), 1.0f, 1e-6f));
    best = best.defined() ? minimum(g, best, e.back()) : e.back();
  }
  // Weights exp(-(e_k / e_min - 1) / 0.01): the argmin, shared among near-equal candidates.
  Tensor num, den;
  for (int k = 0; k < candidates; ++k) {
    const Tensor w = exp(g, affine(g, div(g, e[size_t(k)], best), -100.0f, 100.0f));
    const Tensor ws = scale(g, w, translation_candidate(k, candidates));
    num = num.defined() ? add(g, num, ws) : ws;
    den = den.defined() ? add(g, den, w) : w;
  }
  const Tensor s = div(g, num, den);
  return reshape(g, concat_channels(g, {mul(g, t, s), r}), Shape{N, 6});
}

}  // namespace epc::hmp
