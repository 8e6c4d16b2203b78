#include "engine/memory.hpp"

#include <algorithm>
#include <optional>

#include "engine/context.hpp"
#include "engine/error.hpp"
#include "engine/format.hpp"

namespace epc {
namespace {

constexpr VkDeviceSize kMinBlock = 64ull << 20;  // grows by doubling up to kMaxBlock
constexpr VkDeviceSize kMaxBlock = 512ull << 20;

// Tensors are bound as storage buffers or as (uniform or storage) texel buffers (see
// TexelFormat in recorder.hpp).
constexpr VkBufferUsageFlags kBufferUsage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT |
                                            VK_BUFFER_USAGE_STORAGE_TEXEL_BUFFER_BIT |
                                            VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;

VkDeviceSize align_up(VkDeviceSize v, VkDeviceSize a) { return (v + a - 1) / a * a; }

std::optional<uint32_t> find_type(VkPhysicalDevice pd, uint32_t allowed, VkMemoryPropertyFlags want) {
  VkPhysicalDeviceMemoryProperties mp;
  vkGetPhysicalDeviceMemoryProperties(pd, &mp);
  for (uint32_t i = 0; i < mp.memoryTypeCount; ++i)
    if ((allowed & (1u << i)) && (mp.memoryTypes[i].propertyFlags & want) == want) return i;
  return std::nullopt;
}

}  // namespace

Allocation::~Allocation() {
  if (owner_) owner_->release(kind_, block_, offset_, size_);
}

Allocator::Allocator(Context& ctx) : ctx_(ctx) {
  const auto& lim = ctx.limits();
  alignment_ = std::max<VkDeviceSize>(
      {lim.minStorageBufferOffsetAlignment, lim.minTexelBufferOffsetAlignment, 16, lim.nonCoherentAtomSize});
  VkPhysicalDeviceMaintenance3Properties m3{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MAINTENANCE_3_PROPERTIES};
  VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  p2.pNext = &m3;
  vkGetPhysicalDeviceProperties2(ctx.physical_device(), &p2);
  max_allocation_ = m3.maxMemoryAllocationSize;

  // The memory types a storage buffer may live in, learnt from a probe buffer.
  VkBufferCreateInfo bci{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bci.size = 256;
  bci.usage = kBufferUsage;
  VkBuffer probe;
  vk_check(vkCreateBuffer(ctx.device(), &bci, nullptr, &probe), "vkCreateBuffer");
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(ctx.device(), probe, &req);
  vkDestroyBuffer(ctx.device(), probe, nullptr);

  const VkMemoryPropertyFlags host = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
  if (auto t = find_type(ctx.physical_device(), req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT | host)) {
    device_ = {*t, true, {}, {}};  // unified memory: kernels and host share it
  } else if (auto d = find_type(ctx.physical_device(), req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT)) {
    device_ = {*d, false, {}, {}};
  } else if (auto h = find_type(ctx.physical_device(), req.memoryTypeBits, host)) {
    device_ = {*h, true, {}, {}};
  } else {
    throw Error("no memory type usable for storage buffers on '" + ctx.info().name + "'");
  }
  device_host_visible_ = device_.host_visible;
  auto s = find_type(ctx.physical_device(), req.memoryTypeBits, host);
  if (!s) throw Error("no host-visible memory type for staging buffers on '" + ctx.info().name + "'");
  staging_ = {*s, true, {}, {}};
}

Allocator::~Allocator() {
  for (Pool* p : {&device_, &staging_})
    for (auto& b : p->blocks) {
      if (b.mapped) vkUnmapMemory(ctx_.device(), b.memory);
      vkDestroyBuffer(ctx_.device(), b.buffer, nullptr);
      vkFreeMemory(ctx_.device(), b.memory, nullptr);
    }
}

size_t Allocator::add_block(Pool& p, VkDeviceSize min_size, const std::string& what) {
  VkDeviceSize size = kMinBlock;
  for (size_t i = 0; i < p.blocks.size() && size < kMaxBlock; ++i) size *= 2;
  size = std::min(std::max(size, align_up(min_size, alignment_)), max_allocation_);
  if (size < min_size)
    throw Error("tensor '" + what + "' needs " + format_bytes(min_size) + ", more than the device's largest allocation (" +
                format_bytes(max_allocation_) + ")");
  Block b;
  b.size = size;
  VkBufferCreateInfo bci{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bci.size = size;
  bci.usage = kBufferUsage;
  vk_check(vkCreateBuffer(ctx_.device(), &bci, nullptr, &b.buffer), "vkCreateBuffer");
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(ctx_.device(), b.buffer, &req);
  VkMemoryAllocateInfo mai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  mai.allocationSize = req.size;
  mai.memoryTypeIndex = p.memory_type;
  VkResult r = vkAllocateMemory(ctx_.device(), &mai, nullptr, &b.memory);
  if (r != VK_SUCCESS) {
    vkDestroyBuffer(ctx_.device(), b.buffer, nullptr);
    throw Error("out of device memory allocating tensor '" + what + "' (" + format_bytes(min_size) + "; block of " +
                format_bytes(size) + ", " + format_bytes(p.stats.reserved) + " already reserved): " + vk_result_name(r));
  }
  vk_check(vkBindBufferMemory(ctx_.device(), b.buffer, b.memory, 0), "vkBindBufferMemory");
  if (p.host_visible) vk_check(vkMapMemory(ctx_.device(), b.memory, 0, VK_WHOLE_SIZE, 0, &b.mapped), "vkMapMemory");
  b.free[0] = size;
  p.blocks.push_back(std::move(b));
  p.stats.reserved += size;
  p.stats.blocks = p.blocks.size();
  return p.blocks.size() - 1;
}

std::shared_ptr<Allocation> Allocator::allocate(VkDeviceSize bytes, MemoryKind kind, const std::string& what) {
  if (bytes == 0) throw Error("tensor '" + what + "' has zero size");
  const VkDeviceSize range = ctx_.limits().maxStorageBufferRange;
  if (bytes > range)
    throw Error("tensor '" + what + "' needs " + format_bytes(bytes) + ", over this device's maxStorageBufferRange of " +
                format_bytes(range) + "; split it (e.g. a smaller batch)");
  const VkDeviceSize size = align_up(bytes, alignment_);
  std::lock_guard lock(mutex_);
  Pool& p = pool(kind);
  auto place = [&](size_t bi) -> std::shared_ptr<Allocation> {
    Block& b = p.blocks[bi];
    for (auto it = b.free.begin(); it != b.free.end(); ++it) {
      if (it->second < size) continue;
      const VkDeviceSize off = it->first, left = it->second - size;
      b.free.erase(it);
      if (left) b.free[off + size] = left;
      auto a = std::shared_ptr<Allocation>(new Allocation());
      a->owner_ = this;
      a->kind_ = kind;
      a->block_ = bi;
      a->buffer_ = b.buffer;
      a->offset_ = off;
      a->size_ = size;
      a->mapped_ = b.mapped ? static_cast<char*>(b.mapped) + off : nullptr;
      p.stats.in_use += size;
      p.stats.peak_in_use = std::max(p.stats.peak_in_use, p.stats.in_use);
      return a;
    }
    return nullptr;
  };
  for (size_t bi = 0; bi < p.blocks.size(); ++bi)
    if (auto a = place(bi)) return a;
  return place(add_block(p, size, what));
}

void Allocator::release(MemoryKind kind, size_t block, VkDeviceSize offset, VkDeviceSize size) {
  std::lock_guard lock(mutex_);
  Pool& p = pool(kind);
  auto& fr = p.blocks[block].free;
  auto [it, ok] = fr.emplace(offset, size);
  if (auto next = std::next(it); next != fr.end() && it->first + it->second == next->first) {
    it->second += next->second;
    fr.erase(next);
  }
  if (it != fr.begin()) {
    auto prev = std::prev(it);
    if (prev->first + prev->second == it->first) {
      prev->second += it->second;
      fr.erase(it);
    }
  }
  p.stats.in_use -= size;
}

MemoryStats Allocator::stats(MemoryKind kind) const {
  std::lock_guard lock(mutex_);
  return (kind == MemoryKind::Device ? device_ : staging_).stats;
}

void Allocator::reset_peak() {
  std::lock_guard lock(mutex_);
  device_.stats.peak_in_use = device_.stats.in_use;
  staging_.stats.peak_in_use = staging_.stats.in_use;
}

}  // namespace epc
