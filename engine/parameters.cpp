#include "engine/parameters.hpp"

#include <vector>

#include "engine/context.hpp"
#include "engine/error.hpp"
#include "engine/memory.hpp"
#include "engine/recorder.hpp"

namespace epc {

Tensor ParameterSet::add(const std::string& name, const Shape& shape) {
  if (materialized()) throw Error("parameter '" + name + "' declared after the set was materialised");
  if (by_name_.count(name)) throw Error("parameter '" + name + "' declared twice");
  if (shape.numel() == 0) throw Error("parameter '" + name + "' of shape " + shape.str() + " is empty");
  auto impl = std::make_shared<TensorImpl>();
  impl->shape = shape;
  impl->name = name;
  impl->requires_grad = true;
  impl->id = next_tensor_id();
  by_name_[name] = params_.size();
  params_.emplace_back(std::move(impl));
  return params_.back();
}

Tensor ParameterSet::add_state(const std::string& name, const Shape& shape, float init) {
  if (materialized()) throw Error("state '" + name + "' declared after the set was materialised");
  if (by_name_.count(name)) throw Error("state '" + name + "' declared twice");
  if (shape.numel() == 0) throw Error("state '" + name + "' of shape " + shape.str() + " is empty");
  auto impl = std::make_shared<TensorImpl>();
  impl->shape = shape;
  impl->name = name;
  impl->id = next_tensor_id();
  by_name_[name] = ~states_.size();
  states_.emplace_back(std::move(impl));
  state_init_.push_back(init);
  return states_.back();
}

void ParameterSet::materialize() {
  if (materialized()) throw Error("parameter set materialised twice");
  if (params_.empty() && states_.empty()) throw Error("parameter set has no parameters");
  materialized_ = true;
  const int64_t align = int64_t(ctx_.allocator().alignment() / sizeof(float));
  // Buckets are bound whole (the optimizer, the gradient fill): each within one binding.
  const int64_t capacity = int64_t(max_storage_binding(ctx_) / sizeof(float)) / align * align;
  auto padded = [&](int64_t n) { return (n + align - 1) / align * align; };
  // Greedy packing in declaration order: bucket b holds params [first[b], first[b+1]).
  std::vector<size_t> first{0};
  std::vector<int64_t> sizes{0};
  for (size_t i = 0; i < params_.size(); ++i) {
    const int64_t n = padded(params_[i].numel());
    if (n > capacity)
      throw Error("parameter '" + params_[i].name() + "' " + params_[i].shape().str() +
                  " exceeds the device's maxStorageBufferRange");
    if (sizes.back() + n > capacity) { first.push_back(i); sizes.push_back(0); }
    sizes.back() += n;
  }
  first.push_back(params_.size());
  for (size_t b = 0; b + 1 < first.size() && !params_.empty(); ++b) {
    Bucket bucket;
    bucket.floats = sizes[b];
    bucket.values = Tensor::empty(ctx_, Shape{sizes[b]}, "params.bucket" + std::to_string(b));
    bucket.grads = Tensor::empty(ctx_, Shape{sizes[b]}, "grads.bucket" + std::to_string(b));
    std::vector<float> zeros(size_t(sizes[b]), 0.0f);
    bucket.values.upload(ctx_, zeros);  // padding stays zero, so reductions over buckets are exact
    bucket.grads.upload(ctx_, zeros);
    int64_t at = 0;
    for (size_t i = first[b]; i < first[b + 1]; ++i) {
      TensorImpl* p = params_[i].impl();
      p->storage = bucket.values.impl()->storage;
      p->offset = bucket.values.impl()->offset + VkDeviceSize(at) * sizeof(float);
      grads_[p->id] = Tensor::view(bucket.grads, at, p->shape, p->name + ".grad");
      at += padded(p->shape.numel());
    }
    buckets_.push_back(std::move(bucket));
  }
  for (size_t i = 0; i < states_.size(); ++i) {
    Tensor t = Tensor::empty(ctx_, states_[i].shape(), states_[i].name());
    TensorImpl* p = states_[i].impl();
    p->storage = t.impl()->storage;
    p->offset = t.impl()->offset;
    std::vector<float> init(size_t(t.numel()), state_init_[i]);
    t.upload(ctx_, init);
  }
}

const Tensor& ParameterSet::get(const std::string& name) const {
  auto it = by_name_.find(name);
  if (it == by_name_.end()) throw Error("no parameter or state named '" + name + "'");
  return it->second < params_.size() ? params_[it->second] : states_[~it->second];
}

Tensor ParameterSet::grad(const Tensor& param) const {
  auto it = grads_.find(param.id());
  if (it == grads_.end()) throw Error("'" + param.name() + "' is not a materialised parameter of this set");
  return it->second;
}

int64_t ParameterSet::count() const {
  int64_t n = 0;
  for (const auto& p : params_) n += p.numel();
  return n;
}

void ParameterSet::upload(const std::string& name, std::span<const float> values) {
  if (!materialized()) throw Error("upload to parameter '" + name + "' before materialize()");
  get(name).upload(ctx_, values);
}

void ParameterSet::fill_zero_grads() {
  for (auto& b : buckets_) {
    std::vector<float> zeros(size_t(b.floats), 0.0f);
    b.grads.upload(ctx_, zeros);
  }
}

}  // namespace epc
