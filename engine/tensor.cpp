#include "engine/tensor.hpp"

#include <atomic>
#include <cstring>

#include "engine/context.hpp"
#include "engine/error.hpp"
#include "engine/memory.hpp"

namespace epc {

uint64_t next_tensor_id() {
  static std::atomic<uint64_t> counter{1};
  return counter++;
}

Tensor Tensor::empty(Context& ctx, const Shape& shape, const std::string& name) {
  if (shape.numel() == 0) throw Error("tensor '" + name + "' of shape " + shape.str() + " is empty");
  auto impl = std::make_shared<TensorImpl>();
  impl->storage = ctx.allocator().allocate(VkDeviceSize(shape.numel()) * sizeof(float), MemoryKind::Device, name);
  impl->shape = shape;
  impl->name = name;
  impl->id = next_tensor_id();
  return Tensor(std::move(impl));
}

Tensor Tensor::unbound(Context& ctx, const Shape& shape, const std::string& name) {
  if (shape.numel() == 0) throw Error("tensor '" + name + "' of shape " + shape.str() + " is empty");
  auto impl = std::make_shared<TensorImpl>();
  impl->storage = ctx.allocator().unbound(VkDeviceSize(shape.numel()) * sizeof(float), name);
  impl->shape = shape;
  impl->name = name;
  impl->id = next_tensor_id();
  return Tensor(std::move(impl));
}

Tensor Tensor::view(const Tensor& base, int64_t float_offset, const Shape& shape, const std::string& name) {
  if (!base.defined() || !base.impl_->storage) throw Error("view '" + name + "' of a tensor without storage");
  const VkDeviceSize off = base.impl_->offset + VkDeviceSize(float_offset) * sizeof(float);
  if (float_offset < 0 || off + VkDeviceSize(shape.numel()) * sizeof(float) > base.impl_->storage->size())
    throw Error("view '" + name + "' " + shape.str() + " at +" + std::to_string(float_offset) +
                " lies outside its storage");
  auto impl = std::make_shared<TensorImpl>();
  impl->storage = base.impl_->storage;
  impl->offset = off;
  impl->shape = shape;
  impl->name = name;
  impl->id = next_tensor_id();
  return Tensor(std::move(impl));
}

namespace {

Allocation& bound_storage(const TensorImpl* impl) {
  if (!impl || !impl->storage) throw Error("tensor '" + (impl ? impl->name : std::string("?")) + "' has no storage");
  impl->storage->bind_alone();  // a no-op unless unbound
  return *impl->storage;
}

// The host never touches memory shared by tensors of disjoint lifetimes: what it finds there
// depends on when it looks. Graph::read serves fetched tensors, which are never shared.
void require_own_memory(const TensorImpl* impl, const char* what) {
  if (impl && impl->storage && impl->storage->shared())
    throw Error(std::string(what) + " '" + impl->name +
                "': its memory is reused by other tensors of its graph; fetch() it before the graph is finished");
}

}  // namespace

VkBuffer Tensor::buffer() const { return bound_storage(impl_.get()).buffer(); }

VkDeviceSize Tensor::offset() const { return bound_storage(impl_.get()).offset() + impl_->offset; }

float* Tensor::host_ptr() const {
  if (!impl_ || !impl_->storage) return nullptr;
  require_own_memory(impl_.get(), "host access to");
  void* mapped = bound_storage(impl_.get()).mapped();
  return mapped ? reinterpret_cast<float*>(static_cast<char*>(mapped) + impl_->offset) : nullptr;
}

namespace {

void copy_now(Context& ctx, VkBuffer src, VkDeviceSize src_off, VkBuffer dst, VkDeviceSize dst_off, VkDeviceSize n) {
  VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  ai.commandPool = ctx.command_pool();
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  VkCommandBuffer cmd;
  vk_check(vkAllocateCommandBuffers(ctx.device(), &ai, &cmd), "vkAllocateCommandBuffers");
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  vkBeginCommandBuffer(cmd, &bi);
  // Earlier submissions (a graph's kernels or copies) may have written the source or touched
  // the destination: their writes must be visible to this copy, and it must come after them.
  VkMemoryBarrier before{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  before.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  before.dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  const VkPipelineStageFlags device_stages = VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT;
  vkCmdPipelineBarrier(cmd, device_stages, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 1, &before, 0, nullptr, 0, nullptr);
  VkBufferCopy region{src_off, dst_off, n};
  vkCmdCopyBuffer(cmd, src, dst, 1, &region);
  // The copy's result is read by the host (download) or by later kernels and copies (upload).
  VkMemoryBarrier after{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  after.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
  after.dstAccessMask = VK_ACCESS_HOST_READ_BIT | VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT |
                        VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT | device_stages, 0, 1, &after, 0,
                       nullptr, 0, nullptr);
  vkEndCommandBuffer(cmd);
  ctx.submit_and_wait(cmd);
  vkFreeCommandBuffers(ctx.device(), ctx.command_pool(), 1, &cmd);
}

}  // namespace

void Tensor::upload(Context& ctx, std::span<const float> values) const {
  require_own_memory(impl_.get(), "upload to");
  if (int64_t(values.size()) != numel())
    throw Error("upload to '" + name() + "' " + shape().str() + ": got " + std::to_string(values.size()) +
                " values, expected " + std::to_string(numel()));
  if (float* p = host_ptr()) {
    std::memcpy(p, values.data(), bytes());
    return;
  }
  auto staging = ctx.allocator().allocate(bytes(), MemoryKind::Upload, name() + " (upload staging)");
  std::memcpy(staging->mapped(), values.data(), bytes());
  copy_now(ctx, staging->buffer(), staging->offset(), buffer(), offset(), bytes());
}

std::vector<float> Tensor::download(Context& ctx) const {
  require_own_memory(impl_.get(), "download of");
  std::vector<float> out(static_cast<size_t>(numel()));
  if (const float* p = host_ptr()) {
    std::memcpy(out.data(), p, bytes());
    return out;
  }
  auto staging = ctx.allocator().allocate(bytes(), MemoryKind::Download, name() + " (download staging)");
  copy_now(ctx, buffer(), offset(), staging->buffer(), staging->offset(), bytes());
  std::memcpy(out.data(), staging->mapped(), bytes());
  return out;
}

}  // namespace epc
