#include "engine/optim.hpp"

#include <cmath>

#include "engine/context.hpp"
#include "engine/graph.hpp"
#include "engine/kernel.hpp"
#include "engine/ops/op_common.hpp"
#include "engine/ops/tensor_io.hpp"

namespace epc {
namespace {

struct AdamSpec {  // shaders/adam.comp
  bool decoupled = false;  // MODE 1: decoupled weight decay (AdamW), 0: L2 added to the gradient
  std::vector<uint32_t> constants() const { return spec_words(decoupled); }
};
struct AdamPush { uint32_t n; float beta1, beta2, eps, weight_decay; };  // P of shaders/adam.comp
static_assert(sizeof(AdamPush) == 20);

}  // namespace

Adam::Adam(ParameterSet& params, AdamOptions options) : params_(params), options_(options) {
  if (!params.materialized()) throw Error("Adam: materialize() the parameter set first");
  if (!(options.lr >= 0) || !(options.beta1 >= 0 && options.beta1 < 1) || !(options.beta2 >= 0 && options.beta2 < 1) ||
      !(options.eps > 0) || !(options.weight_decay >= 0))
    throw Error("Adam: need lr >= 0, 0 <= beta1, beta2 < 1, eps > 0, weight_decay >= 0");
  for (const Bucket& b : params.buckets()) {
    std::vector<float> zeros(size_t(b.floats), 0.0f);
    m_.push_back(Tensor::empty(params.ctx(), b.values.shape(), b.values.name() + ".adam_m"));
    v_.push_back(Tensor::empty(params.ctx(), b.values.shape(), b.values.name() + ".adam_v"));
    m_.back().upload(params.ctx(), zeros);
    v_.back().upload(params.ctx(), zeros);
  }
}

Tensor Adam::moment(int which, const Tensor& param) const {
  const auto& buckets = params_.buckets();
  for (size_t i = 0; i < buckets.size(); ++i) {
    const Tensor& values = buckets[i].values;
    if (param.impl()->storage != values.impl()->storage) continue;
    const auto at = int64_t((param.offset() - values.offset()) / sizeof(float));
    const Tensor& base = which == 0 ? m_[i] : v_[i];
    return Tensor::view(base, at, param.shape(), param.name() + (which == 0 ? ".adam_m" : ".adam_v"));
  }
  throw Error("Adam: '" + param.name() + "' is not a parameter of this optimizer");
}

void Adam::record_step(Graph& g) {
  Graph::OpScope scope(g, "adam");
  if (!g.backward_done() && g.rec().command_count() != 0)
    throw Error("adam: record the step after backward(), or in a graph of its own");
  Tensor hyper = g.input(Shape{4}, "adam.hyper");
  const AdamSpec spec{.decoupled = options_.decoupled_weight_decay};
  const auto& buckets = params_.buckets();
  for (size_t i = 0; i < buckets.size(); ++i) {
    const uint32_t n = ops::detail::u32(buckets[i].floats, "adam");
    if (n % 4 != 0) throw Error("adam: bucket of " + std::to_string(n) + " floats is not vec4-padded");
    // The gradients through a texel buffer where they fit (ops/tensor_io.hpp).
    const bool texel = ops::detail::texel_inputs(g.ctx(), {buckets[i].grads});
    const Kernel& k = ops::detail::io_kernel(g.ctx(), "adam", 5, texel, {1}, spec);
    const AdamPush push{n, options_.beta1, options_.beta2, options_.eps, options_.weight_decay};
    g.rec().dispatch("adam", k,
                     {{buckets[i].values, Access::ReadWrite}, ops::detail::io_input(buckets[i].grads, texel),
                      {m_[i], Access::ReadWrite}, {v_[i], Access::ReadWrite}, {hyper, Access::Read}},
                     push, ops::detail::ew_grid(n), {12.0 * n, 7.0 * 4 * n});
  }
  g.on_before_run([this, &g, hyper] {
    ++step_;
    const double t = double(step_);
    const float h[4] = {options_.lr, float(1.0 / (1.0 - std::pow(double(options_.beta1), t))),
                        float(1.0 / (1.0 - std::pow(double(options_.beta2), t))), float(t)};
    g.set_input(hyper, h);
  });
}

}  // namespace epc
