#include "engine/memory.hpp"

#include <algorithm>
#include <cstring>
#include <set>
#include <utility>

#include "engine/context.hpp"
#include "engine/error.hpp"
#include "engine/format.hpp"

namespace epc {
namespace {

constexpr VkDeviceSize kMinBlock = 64ull << 20;  // tensor blocks grow by doubling up to kMaxBlock
constexpr VkDeviceSize kMaxBlock = 512ull << 20;
constexpr VkDeviceSize kMinStagingBlock = 16ull << 20;  // staging holds one step's inputs or outputs

// Tensors are bound as storage buffers or as (uniform or storage) texel buffers (see
// TexelFormat in recorder.hpp).
constexpr VkBufferUsageFlags kBufferUsage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT |
                                            VK_BUFFER_USAGE_STORAGE_TEXEL_BUFFER_BIT |
                                            VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;

constexpr VkMemoryPropertyFlags kDeviceLocal = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
constexpr VkMemoryPropertyFlags kHostVisible = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT;
constexpr VkMemoryPropertyFlags kHostMapped = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
constexpr VkMemoryPropertyFlags kHostCached = VK_MEMORY_PROPERTY_HOST_CACHED_BIT;
// Never for plain buffers: lazily allocated memory is for transient attachments, protected
// memory needs protected queues, and the AMD device-coherent types need a feature we do not enable.
constexpr VkMemoryPropertyFlags kExcluded = VK_MEMORY_PROPERTY_LAZILY_ALLOCATED_BIT | VK_MEMORY_PROPERTY_PROTECTED_BIT |
                                            VK_MEMORY_PROPERTY_DEVICE_COHERENT_BIT_AMD |
                                            VK_MEMORY_PROPERTY_DEVICE_UNCACHED_BIT_AMD;

VkDeviceSize align_up(VkDeviceSize v, VkDeviceSize a) { return (v + a - 1) / a * a; }
VkDeviceSize align_down(VkDeviceSize v, VkDeviceSize a) { return v / a * a; }

std::string flag_names(VkMemoryPropertyFlags f) {
  std::string s;
  auto add = [&](VkMemoryPropertyFlags bit, const char* name) {
    if (f & bit) s += (s.empty() ? "" : "|") + std::string(name);
  };
  add(kDeviceLocal, "device-local");
  add(kHostVisible, "host-visible");
  add(VK_MEMORY_PROPERTY_HOST_COHERENT_BIT, "coherent");
  add(kHostCached, "cached");
  return s.empty() ? "no flags" : s;
}

// The policy's view of one device's memory.
struct Heaps {
  const MemoryPolicyInput& in;
  VkDeviceSize vram = 0;  // the largest device-local heap

  explicit Heaps(const MemoryPolicyInput& input) : in(input) {
    for (uint32_t h = 0; h < in.memory.memoryHeapCount; ++h)
      if (in.memory.memoryHeaps[h].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT)
        vram = std::max(vram, in.memory.memoryHeaps[h].size);
  }
  VkMemoryPropertyFlags flags(uint32_t t) const { return in.memory.memoryTypes[t].propertyFlags; }
  uint32_t heap(uint32_t t) const { return in.memory.memoryTypes[t].heapIndex; }
  bool has(uint32_t t, VkMemoryPropertyFlags f) const { return (flags(t) & f) == f; }
  // A host-visible device-local heap at least half the size of the largest device-local heap
  // is all of VRAM (resizable BAR) or all of memory (UMA); the classic BAR window is 256 MiB.
  bool large(uint32_t t) const { return in.memory.memoryHeaps[heap(t)].size * 2 >= vram; }
  bool bar_window(uint32_t t) const { return has(t, kDeviceLocal | kHostVisible) && !large(t); }

  // The usable types with all of `need`, ordered by rank (lower first; stable, so the driver's
  // order, which the spec sorts fastest-first among equal flags, breaks ties). rank < 0 excludes.
  template <class Rank>
  std::vector<uint32_t> ordered(VkMemoryPropertyFlags need, Rank rank) const {
    std::vector<std::pair<int, uint32_t>> ranked;
    for (uint32_t t = 0; t < in.memory.memoryTypeCount; ++t) {
      if (!(in.allowed_types & (1u << t)) || (flags(t) & kExcluded) || !has(t, need)) continue;
      if (int r = rank(t); r >= 0) ranked.push_back({r, t});
    }
    std::stable_sort(ranked.begin(), ranked.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    std::vector<uint32_t> out;
    for (const auto& [r, t] : ranked) out.push_back(t);
    return out;
  }

  std::string heap_list() const {
    std::string s;
    for (uint32_t h = 0; h < in.memory.memoryHeapCount; ++h) {
      const VkMemoryHeap& mh = in.memory.memoryHeaps[h];
      s += (h ? ", " : "") + std::to_string(h) + ": " + format_bytes(mh.size) +
           ((mh.flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT) ? " device-local" : " host");
      if (h < in.heap_budgets.size() && in.heap_budgets[h]) s += " (budget " + format_bytes(in.heap_budgets[h]) + ")";
    }
    return s;
  }
  std::string type_list(const std::vector<uint32_t>& types) const {
    std::string s;
    for (size_t i = 0; i < types.size(); ++i)
      s += (i ? ", " : "") + std::to_string(types[i]) + " (heap " + std::to_string(heap(types[i])) + ", " +
           flag_names(flags(types[i])) + ")";
    return s;
  }
};

}  // namespace

const char* memory_mode_name(MemoryMode m) {
  switch (m) {
    case MemoryMode::Auto: return "auto";
    case MemoryMode::Unified: return "unified";
    case MemoryMode::Discrete: return "discrete";
  }
  return "?";
}

std::optional<MemoryMode> parse_memory_mode(std::string_view s) {
  for (MemoryMode m : {MemoryMode::Auto, MemoryMode::Unified, MemoryMode::Discrete})
    if (s == memory_mode_name(m)) return m;
  return std::nullopt;
}

MemoryPolicy choose_memory_policy(const MemoryPolicyInput& in) {
  const Heaps h(in);
  MemoryPolicy p;
  // Integrated GPUs and CPU devices share memory with the host; anything else (discrete,
  // virtual, unknown) gets staging, which is correct everywhere, only slower on UMA.
  const bool uma = in.device_type == VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU || in.device_type == VK_PHYSICAL_DEVICE_TYPE_CPU;
  p.mode = in.mode != MemoryMode::Auto ? in.mode : uma ? MemoryMode::Unified : MemoryMode::Discrete;
  p.device_host_mapped = p.mode == MemoryMode::Unified;
  p.resizable_bar = !h.ordered(kDeviceLocal | kHostMapped, [&](uint32_t t) { return h.large(t) ? 0 : -1; }).empty();

  if (p.mode == MemoryMode::Unified) {
    // Host-mapped tensors: all of device memory first, then host memory the device reaches
    // (slower for kernels), the BAR window last.
    p.device_types = h.ordered(kHostMapped, [&](uint32_t t) {
      return h.has(t, kDeviceLocal) ? (h.large(t) ? 0 : 2) : 1;
    });
  } else {
    // Device-local memory the host never maps; the host-visible VRAM type only when it is all of
    // VRAM (resizable BAR). Host memory is the last resort before the BAR window.
    p.device_types = h.ordered(0, [&](uint32_t t) {
      if (h.has(t, kDeviceLocal)) return !h.has(t, kHostVisible) ? 0 : h.large(t) ? 1 : 3;
      return h.has(t, kHostMapped) ? 2 : -1;
    });
    // Uploads are written once, sequentially: uncached (write-combined) system memory is what
    // they need and leaves the BAR window to others. Downloads are read by the host: HOST_CACHED
    // reads run at memory speed, uncached ones at a fraction of it.
    p.upload_types = h.ordered(kHostMapped, [&](uint32_t t) {
      return (h.has(t, kDeviceLocal) ? (h.large(t) ? 2 : 4) : 0) + (h.has(t, kHostCached) ? 1 : 0);
    });
    p.download_types = h.ordered(kHostMapped, [&](uint32_t t) {
      return (h.has(t, kDeviceLocal) ? (h.large(t) ? 2 : 4) : 0) + (h.has(t, kHostCached) ? 0 : 1);
    });
  }
  auto none = [&](const char* pool) {
    std::string types;
    for (uint32_t t = 0; t < in.memory.memoryTypeCount; ++t)
      types += (t ? ", " : "") + std::to_string(t) + " (heap " + std::to_string(h.heap(t)) + ", " +
               flag_names(h.flags(t)) + ")";
    char bits[16];
    std::snprintf(bits, sizeof bits, "0x%x", in.allowed_types);
    return Error(std::string("no memory type usable for ") + pool + " (" + memory_mode_name(p.mode) +
                 " memory policy; buffers may use memoryTypeBits " + bits + "; the device's types: " + types + ")");
  };
  if (p.device_types.empty()) throw none("tensors");
  if (p.mode == MemoryMode::Discrete && p.upload_types.empty()) throw none("upload staging");
  if (p.mode == MemoryMode::Discrete && p.download_types.empty()) throw none("download staging");

  std::string d = std::string(memory_mode_name(p.mode)) + (in.mode == MemoryMode::Auto ? " (auto)" : " (forced)");
  const uint32_t dt = p.device_types.front();
  if (p.device_host_mapped) {
    d += ": tensors host-mapped in type " + h.type_list({dt}) + ", no staging";
  } else {
    d += ": tensors in type " + h.type_list({dt});
    if (!h.has(dt, kDeviceLocal)) d += " [host memory: no device-local type fits]";
    d += ", upload staging type " + h.type_list({p.upload_types.front()}) + ", download staging type " +
         h.type_list({p.download_types.front()});
  }
  if (p.device_types.size() > 1) {
    std::string rest;
    for (size_t i = 1; i < p.device_types.size(); ++i) rest += (i > 1 ? ", " : "") + std::to_string(p.device_types[i]);
    d += "; fallback types " + rest;
  }
  if (in.device_type == VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU)
    d += std::string("; resizable BAR: ") + (p.resizable_bar ? "yes" : "no");
  p.description = d + "; heaps " + h.heap_list();
  return p;
}

VkDeviceSize usable_device_memory(const VkPhysicalDeviceMemoryProperties& memory,
                                  const std::vector<VkDeviceSize>& heap_budgets) {
  VkDeviceSize local = 0, any = 0;
  for (uint32_t h = 0; h < memory.memoryHeapCount; ++h) {
    VkDeviceSize s = memory.memoryHeaps[h].size;
    if (h < heap_budgets.size() && heap_budgets[h]) s = std::min(s, heap_budgets[h]);
    any = std::max(any, s);
    if (memory.memoryHeaps[h].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT) local = std::max(local, s);
  }
  return local ? local : any;
}

HeapBudgets query_heap_budgets(VkPhysicalDevice pd) {
  // A physical-device query of a device extension needs the extension supported, not enabled
  // (VK_KHR_get_physical_device_properties2, core in 1.1).
  HeapBudgets out;
  VkPhysicalDeviceProperties props;
  vkGetPhysicalDeviceProperties(pd, &props);
  if (props.apiVersion < VK_API_VERSION_1_1) return out;
  uint32_t n = 0;
  vkEnumerateDeviceExtensionProperties(pd, nullptr, &n, nullptr);
  std::vector<VkExtensionProperties> ext(n);
  vkEnumerateDeviceExtensionProperties(pd, nullptr, &n, ext.data());
  const bool supported = std::any_of(ext.begin(), ext.end(), [](const VkExtensionProperties& e) {
    return std::strcmp(e.extensionName, VK_EXT_MEMORY_BUDGET_EXTENSION_NAME) == 0;
  });
  if (!supported) return out;
  VkPhysicalDeviceMemoryBudgetPropertiesEXT budget{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MEMORY_BUDGET_PROPERTIES_EXT};
  VkPhysicalDeviceMemoryProperties2 mp{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MEMORY_PROPERTIES_2};
  mp.pNext = &budget;
  vkGetPhysicalDeviceMemoryProperties2(pd, &mp);
  const uint32_t heaps = mp.memoryProperties.memoryHeapCount;
  out.budget.assign(budget.heapBudget, budget.heapBudget + heaps);
  out.usage.assign(budget.heapUsage, budget.heapUsage + heaps);
  return out;
}

Allocation::~Allocation() {
  if (owner_ && state_ == State::Owned) owner_->release(kind_, block_, offset_, size_);
}

void Allocation::bind_to(std::shared_ptr<Allocation> backing, VkDeviceSize offset) {
  if (offset + size_ > backing->size()) throw Error("'" + what_ + "' placed outside its arena");
  buffer_ = backing->buffer();
  offset_ = backing->offset() + offset;
  mapped_ = backing->mapped() ? static_cast<char*>(backing->mapped()) + offset : nullptr;
  backing_ = std::move(backing);
}

void Allocation::bind_alone() {
  if (state_ != State::Unbound) return;
  bind_to(owner_->allocate(size_, kind_, what_), 0);
  state_ = State::Alone;
}

void Allocation::bind_shared(std::shared_ptr<Allocation> arena, VkDeviceSize offset) {
  if (state_ != State::Unbound) throw Error("'" + what_ + "' is bound already");
  if (offset % owner_->alignment() != 0) throw Error("'" + what_ + "' placed at a misaligned offset");
  bind_to(std::move(arena), offset);
  state_ = State::Shared;
}

Allocator::Allocator(Context& ctx, AllocatorOptions options) : ctx_(ctx), options_(options) {
  const auto& lim = ctx.limits();
  alignment_ = std::max<VkDeviceSize>(
      {lim.minStorageBufferOffsetAlignment, lim.minTexelBufferOffsetAlignment, 16, lim.nonCoherentAtomSize});
  VkPhysicalDeviceMaintenance3Properties m3{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MAINTENANCE_3_PROPERTIES};
  VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  p2.pNext = &m3;
  vkGetPhysicalDeviceProperties2(ctx.physical_device(), &p2);
  max_allocation_ = m3.maxMemoryAllocationSize;

  // The memory types a tensor buffer may live in, learnt from a probe buffer (the spec makes
  // memoryTypeBits the same for every buffer of the same usage).
  VkBufferCreateInfo bci{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bci.size = 256;
  bci.usage = kBufferUsage;
  VkBuffer probe;
  vk_check(vkCreateBuffer(ctx.device(), &bci, nullptr, &probe), "vkCreateBuffer");
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(ctx.device(), probe, &req);
  vkDestroyBuffer(ctx.device(), probe, nullptr);

  vkGetPhysicalDeviceMemoryProperties(ctx.physical_device(), &memory_);
  MemoryPolicyInput in;
  in.device_type = ctx.info().type;
  in.memory = memory_;
  in.allowed_types = req.memoryTypeBits;
  in.heap_budgets = query_heap_budgets(ctx.physical_device()).budget;
  in.mode = options_.mode;
  if (options_.heap_limit) {
    in.heap_budgets.resize(memory_.memoryHeapCount, 0);
    for (uint32_t h = 0; h < memory_.memoryHeapCount; ++h)
      in.heap_budgets[h] = std::min(in.heap_budgets[h] ? in.heap_budgets[h] : memory_.memoryHeaps[h].size,
                                    options_.heap_limit);
  }
  try {
    policy_ = choose_memory_policy(in);
  } catch (const Error& e) {
    throw Error("device '" + ctx.info().name + "': " + e.what());
  }
  device_ = {"tensor memory", policy_.device_types, policy_.device_host_mapped, kMinBlock, {}, {}};
  // Under the unified policy nothing is staged; should anything ask, staging is tensor memory.
  const bool staged = !policy_.upload_types.empty();
  upload_ = {"upload staging", staged ? policy_.upload_types : policy_.device_types, true, kMinStagingBlock, {}, {}};
  download_ = {"download staging", staged ? policy_.download_types : policy_.device_types, true, kMinStagingBlock, {}, {}};
}

Allocator::~Allocator() {
  for (Pool* p : {&device_, &upload_, &download_})
    for (auto& b : p->blocks) {
      if (b.mapped) vkUnmapMemory(ctx_.device(), b.memory);
      vkDestroyBuffer(ctx_.device(), b.buffer, nullptr);
      vkFreeMemory(ctx_.device(), b.memory, nullptr);
    }
}

Allocator::Pool& Allocator::pool(MemoryKind kind) {
  switch (kind) {
    case MemoryKind::Upload: return upload_;
    case MemoryKind::Download: return download_;
    default: return device_;
  }
}

const Allocator::Pool& Allocator::pool(MemoryKind kind) const {
  switch (kind) {
    case MemoryKind::Upload: return upload_;
    case MemoryKind::Download: return download_;
    default: return device_;
  }
}

VkDeviceSize Allocator::reserved_in_heap(uint32_t heap) const {
  VkDeviceSize r = 0;
  for (const Pool* p : {&device_, &upload_, &download_})
    for (const Block& b : p->blocks)
      if (memory_.memoryTypes[b.type].heapIndex == heap) r += b.size;
  return r;
}

bool Allocator::try_block(Pool& p, uint32_t type, VkDeviceSize size, VkResult& result) {
  Block b;
  b.size = size;
  b.type = type;
  VkBufferCreateInfo bci{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bci.size = size;
  bci.usage = kBufferUsage;
  vk_check(vkCreateBuffer(ctx_.device(), &bci, nullptr, &b.buffer), "vkCreateBuffer");
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(ctx_.device(), b.buffer, &req);
  // An allocation larger than its heap is invalid usage, not merely a failure.
  result = req.size > memory_.memoryHeaps[memory_.memoryTypes[type].heapIndex].size ? VK_ERROR_OUT_OF_DEVICE_MEMORY
                                                                                     : VK_SUCCESS;
  if (result == VK_SUCCESS) {
    VkMemoryAllocateInfo mai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    mai.allocationSize = req.size;
    mai.memoryTypeIndex = type;
    result = vkAllocateMemory(ctx_.device(), &mai, nullptr, &b.memory);
  }
  if (result == VK_SUCCESS) result = vkBindBufferMemory(ctx_.device(), b.buffer, b.memory, 0);
  if (result == VK_SUCCESS && p.mapped) result = vkMapMemory(ctx_.device(), b.memory, 0, VK_WHOLE_SIZE, 0, &b.mapped);
  if (result != VK_SUCCESS) {
    if (b.memory) vkFreeMemory(ctx_.device(), b.memory, nullptr);
    vkDestroyBuffer(ctx_.device(), b.buffer, nullptr);
    return false;
  }
  b.free[0] = size;
  p.blocks.push_back(std::move(b));
  p.stats.reserved += size;
  p.stats.blocks = p.blocks.size();
  return true;
}

size_t Allocator::add_block(Pool& p, VkDeviceSize min_size, const std::string& what) {
  const VkDeviceSize needed = align_up(min_size, alignment_);
  if (needed > max_allocation_)
    throw Error("tensor '" + what + "' needs " + format_bytes(min_size) + ", more than the device's largest allocation (" +
                format_bytes(max_allocation_) + ")");
  VkDeviceSize desired = p.min_block;
  for (size_t i = 0; i < p.blocks.size() && desired < kMaxBlock; ++i) desired *= 2;
  desired = std::min(std::max(desired, needed), max_allocation_);

  // Room per heap: the test limit is a hard cap; else the budget (which counts every
  // allocation of this process) or, without VK_EXT_memory_budget, the heap size less what this
  // allocator reserved.
  const HeapBudgets hb = options_.heap_limit ? HeapBudgets{} : query_heap_budgets(ctx_.physical_device());
  auto room = [&](uint32_t heap) -> VkDeviceSize {
    const VkDeviceSize size = memory_.memoryHeaps[heap].size, ours = reserved_in_heap(heap);
    if (options_.heap_limit) {
      const VkDeviceSize cap = std::min(size, options_.heap_limit);
      return cap > ours ? cap - ours : 0;
    }
    if (heap < hb.budget.size() && hb.budget[heap]) return hb.budget[heap] > hb.usage[heap] ? hb.budget[heap] - hb.usage[heap] : 0;
    return size > ours ? size - ours : 0;
  };

  // First within the room of each admissible type in turn, halving the block down to what the
  // tensor needs; then (unless the limit is hard) the bare need in each type, since budgets are
  // estimates and the driver has the last word.
  std::set<std::pair<uint32_t, VkDeviceSize>> tried;
  std::string failures;
  for (int pass = 0; pass < (options_.heap_limit ? 1 : 2); ++pass) {
    for (uint32_t type : p.types) {
      const uint32_t heap = memory_.memoryTypes[type].heapIndex;
      VkDeviceSize size = pass == 0 ? std::min(desired, align_down(room(heap), alignment_)) : needed;
      if (size < needed) continue;
      for (;;) {
        VkResult r = VK_SUCCESS;
        if (tried.insert({type, size}).second) {
          if (try_block(p, type, size, r)) return p.blocks.size() - 1;
          failures += "; type " + std::to_string(type) + " block of " + format_bytes(size) + ": " + vk_result_name(r);
        }
        if (size == needed) break;
        size = std::max(needed, align_down(size / 2, alignment_));
      }
    }
  }

  std::set<uint32_t> heaps;
  for (uint32_t type : p.types) heaps.insert(memory_.memoryTypes[type].heapIndex);
  std::string heap_text;
  for (uint32_t heap : heaps) {
    heap_text += (heap_text.empty() ? "" : "; ") + std::string("heap ") + std::to_string(heap) + " (" +
                 format_bytes(memory_.memoryHeaps[heap].size) + "): " + format_bytes(reserved_in_heap(heap)) +
                 " reserved by EPC-VK";
    if (options_.heap_limit) heap_text += ", test limit " + format_bytes(options_.heap_limit);
    else if (heap < hb.budget.size() && hb.budget[heap])
      heap_text += ", budget " + format_bytes(hb.budget[heap]) + " of which " + format_bytes(hb.usage[heap]) + " in use";
  }
  std::string types;
  for (size_t i = 0; i < p.types.size(); ++i) types += (i ? ", " : "") + std::to_string(p.types[i]);
  throw Error("out of memory for tensor '" + what + "' (" + format_bytes(min_size) + ", " + p.name + ", " +
              memory_mode_name(policy_.mode) + " policy, memory types " + types + "): " + heap_text +
              (failures.empty() ? "; no heap has room for it" : failures) +
              "; reduce the batch or image size, or free other tensors");
}

void Allocator::reserve_first_block() {
  std::lock_guard lock(mutex_);
  if (device_.blocks.empty()) add_block(device_, kMinBlock, "first block of tensor memory");
}

void Allocator::check_range(VkDeviceSize bytes, const std::string& what) const {
  if (bytes == 0) throw Error("tensor '" + what + "' has zero size");
  // Ops bind larger tensors than maxStorageBufferRange in slices (max_storage_binding); the
  // limit here is one device allocation.
  if (bytes > max_tensor_bytes())
    throw Error("tensor '" + what + "' needs " + format_bytes(bytes) + ", more than the device's largest allocation (" +
                format_bytes(max_tensor_bytes()) + ", maxMemoryAllocationSize); reduce the batch or image size");
}

std::shared_ptr<Allocation> Allocator::allocate(VkDeviceSize bytes, MemoryKind kind, const std::string& what) {
  check_range(bytes, what);
  return place(bytes, kind, what);
}

std::shared_ptr<Allocation> Allocator::unbound(VkDeviceSize bytes, const std::string& what) {
  check_range(bytes, what);
  auto a = std::shared_ptr<Allocation>(new Allocation());
  a->state_ = Allocation::State::Unbound;
  a->owner_ = this;
  a->size_ = align_up(bytes, alignment_);
  a->what_ = what;
  return a;
}

VkDeviceSize Allocator::max_arena_bytes() const { return align_down(std::min(kMaxBlock, max_allocation_), alignment_); }
VkDeviceSize Allocator::max_tensor_bytes() const { return align_down(max_allocation_, alignment_); }

std::shared_ptr<Allocation> Allocator::arena(VkDeviceSize bytes, const std::string& what) {
  if (bytes == 0) throw Error("arena '" + what + "' has zero size");
  return place(bytes, MemoryKind::Device, what);
}

std::shared_ptr<Allocation> Allocator::place(VkDeviceSize bytes, MemoryKind kind, const std::string& what) {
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
  return pool(kind).stats;
}

void Allocator::reset_peak() {
  std::lock_guard lock(mutex_);
  for (Pool* p : {&device_, &upload_, &download_}) p->stats.peak_in_use = p->stats.in_use;
}

}  // namespace epc
