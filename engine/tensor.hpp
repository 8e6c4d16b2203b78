#pragma once
// Tensor: a float32 array of rank 1..4 in row-major (NCHW for images) order, living in a
// range of a device buffer. Tensors are cheap handles; copies share the storage.
#include <array>
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

namespace epc {

class Allocation;
class Context;

class Shape {
 public:
  Shape() = default;
  Shape(std::initializer_list<int64_t> dims);
  explicit Shape(const std::vector<int64_t>& dims);

  size_t rank() const { return rank_; }
  int64_t operator[](size_t i) const { return dims_[i]; }
  int64_t numel() const;
  // Dims right-aligned into 4, leading ones added: {C} -> {1,1,1,C}; {N,C,H,W} unchanged.
  std::array<int64_t, 4> padded4() const;
  std::vector<int64_t> dims() const { return {dims_.begin(), dims_.begin() + rank_}; }
  std::string str() const;  // "[4, 64, 128, 416]"
  bool operator==(const Shape& o) const;
  bool operator!=(const Shape& o) const { return !(*this == o); }

 private:
  std::array<int64_t, 4> dims_{};
  size_t rank_ = 0;
};

struct TensorImpl {
  std::shared_ptr<Allocation> storage;  // null until materialised (parameters declared first)
  VkDeviceSize offset = 0;              // bytes into storage
  Shape shape;
  std::string name;
  bool requires_grad = false;
  uint64_t id = 0;
};

class Tensor {
 public:
  Tensor() = default;
  explicit Tensor(std::shared_ptr<TensorImpl> impl) : impl_(std::move(impl)) {}

  // A new tensor in device memory; contents undefined.
  static Tensor empty(Context& ctx, const Shape& shape, const std::string& name);
  // The same with its memory bound later: by its graph's memory plan (Graph::alloc), or on the
  // first use of its address (buffer(), offset(), host_ptr(), upload, download).
  static Tensor unbound(Context& ctx, const Shape& shape, const std::string& name);
  // A view of `numel(shape)` floats starting `float_offset` floats into `base`'s storage.
  static Tensor view(const Tensor& base, int64_t float_offset, const Shape& shape, const std::string& name);

  bool defined() const { return impl_ != nullptr; }
  const Shape& shape() const { return impl_->shape; }
  int64_t numel() const { return impl_->shape.numel(); }
  VkDeviceSize bytes() const { return VkDeviceSize(numel()) * sizeof(float); }
  const std::string& name() const { return impl_->name; }
  bool requires_grad() const { return impl_->requires_grad; }
  void set_requires_grad(bool r) { impl_->requires_grad = r; }
  uint64_t id() const { return impl_->id; }

  VkBuffer buffer() const;
  VkDeviceSize offset() const;  // bytes into buffer()
  float* host_ptr() const;      // nullptr unless tensor memory is host-mapped (the unified policy)
  // Bytes into its storage, known before the storage is bound. Storages start at multiples of
  // Allocator::alignment(), which the storage- and texel-buffer offset alignments divide, so
  // this decides whether a binding of the tensor is aligned.
  VkDeviceSize offset_in_storage() const { return impl_->offset; }

  // Immediate transfers (wait for the device); for setup and tests, not inside a step.
  void upload(Context& ctx, std::span<const float> values) const;
  std::vector<float> download(Context& ctx) const;

  TensorImpl* impl() const { return impl_.get(); }
  const std::shared_ptr<TensorImpl>& shared() const { return impl_; }
  bool same_as(const Tensor& o) const { return impl_ == o.impl_; }

 private:
  std::shared_ptr<TensorImpl> impl_;
};

uint64_t next_tensor_id();

}  // namespace epc
