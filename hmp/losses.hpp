#pragma once
// EPC losses (paper section 3, eq. 3-6): reductions and point-wise terms, plus the umbrella
// include of every loss op. Formulas, sources and conventions: docs/losses.md.
//   photometric.hpp  ssim_loss_map, photometric_map        (eq. 4, L_bi-vs)
//   smoothness.hpp   smoothness, edge_affinity, motion_smoothness   (depth/flow smoothness, kappa, L_ms)
//   normals.hpp      normals_from_depth, depth_normal_smoothness, normal_smoothness, dne_losses (L_dne)
//   losses.hpp       masked_mean, neg_log_one_minus         (masked averages, L_vis)
// Every op validates all of its inputs before it records anything (a rejected call throws
// epc::Error naming the op and the shapes and leaves the graph usable), records fused
// forward dispatches, and a backward for each differentiable input that requires a gradient.
#include <array>
#include <cstdint>
#include <string>

#include "engine/graph.hpp"
#include "hmp/normals.hpp"
#include "hmp/photometric.hpp"
#include "hmp/smoothness.hpp"

namespace epc::hmp {

// sum(x * m) / max(sum(m'), eps) -> shape {1}, where m' is the mask broadcast to x's shape:
// mask has x's shape, or x is [N,C,H,W] and mask [N,1,H,W] (then sum(m') = C * sum(mask), so
// the masked mean of a constant is that constant). Two-pass deterministic reduction.
// Gradients for x and mask (for the mask: through both sums; the denominator's gradient is
// zero where eps is active).
Tensor masked_mean(Graph& g, const Tensor& x, const Tensor& mask, float eps = 1e-6f);

// L_vis of eq. 3 point-wise: -log(1 - clamp(S, 0, 1 - 1e-6)), any shape; the gradient
// 1 / (1 - S) on [0, 1 - 1e-6] and 0 where the clamp is active.
constexpr float kNegLogMax = 1.0f - 1e-6f;
Tensor neg_log_one_minus(Graph& g, const Tensor& s);

namespace loss_detail {

struct Dims {
  uint32_t n = 0, c = 0, h = 0, w = 0;
  uint64_t plane() const { return uint64_t(h) * w; }
  uint64_t numel() const { return uint64_t(n) * c * h * w; }
};

// Defined and of rank 4 ([N,C,H,W]), or Error("<op>: <what> 'name' [..] must be ...").
Dims dims4(const Tensor& t, const char* op, const char* what);
// Error("<op>: <what>") helper.
[[noreturn]] void fail(const char* op, const std::string& what);
// A 4-float tensor bound where a shader variant does not use a binding.
Tensor unused_binding(Graph& g);
// Workgroups (8 x 8 invocations, shaders/common/loss_common.glsl) for one invocation per run
// of 4 pixels of `planes` x h rows of width w: (ceil(ceil(w / 4) / 8), ceil(h / 8), planes).
// Error naming `op` when planes exceed the device's workgroup count limit in z.
std::array<uint32_t, 3> run_grid(Graph& g, uint64_t planes, uint32_t h, uint32_t w, const char* op);
// The same for one invocation per pixel: (ceil(w / 8), ceil(h / 8), planes).
std::array<uint32_t, 3> pixel_grid(Graph& g, uint64_t planes, uint32_t h, uint32_t w, const char* op);
// Workgroups for blocks of `rows` rows x 4 pixels: (ceil(ceil(w / 4) / 8), ceil(h / (8 rows)), planes).
std::array<uint32_t, 3> block_grid(Graph& g, uint64_t planes, uint32_t h, uint32_t w, uint32_t rows, const char* op);
constexpr uint32_t kSsimRows = 8;  // SSIM_ROWS of shaders/common/loss_ssim.glsl
// ceil(w / 4): the runs of one row.
inline uint32_t runs_per_row(uint32_t w) { return (w + 3) / 4; }

}  // namespace loss_detail
}  // namespace epc::hmp
