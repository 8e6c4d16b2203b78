#pragma once
// Device memory: large VkDeviceMemory blocks, each bound to one VkBuffer, sub-allocated
// first-fit with coalescing. A tensor is a range of such a buffer, so binding it is a
// (buffer, offset, range) descriptor and no per-tensor Vulkan object exists.
//
// Which memory types the blocks come from is the memory policy (choose_memory_policy, a pure
// function of the device's memory properties; docs/engine.md, "Memory"):
//   unified   integrated GPUs and CPU devices: one host-mapped DEVICE_LOCAL|HOST_VISIBLE pool;
//             the host writes inputs and reads outputs in place, no staging.
//   discrete  discrete GPUs: tensors in DEVICE_LOCAL memory the host never maps (not the small
//             BAR heap), uploads through a HOST_VISIBLE|HOST_COHERENT staging pool, downloads
//             through a HOST_CACHED one where the device has it.
// EPC_MEMORY=auto|unified|discrete overrides the choice; discrete on lavapipe emulates a GPU.
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <vulkan/vulkan.h>

namespace epc {

class Context;

enum class MemoryKind {
  Device,    // where kernels read and write; host-mapped only under the unified policy
  Upload,    // host-visible staging for host -> device copies (discrete policy)
  Download,  // host-visible staging for device -> host copies, HOST_CACHED where possible
};

enum class MemoryMode { Auto, Unified, Discrete };
const char* memory_mode_name(MemoryMode m);
std::optional<MemoryMode> parse_memory_mode(std::string_view s);

// What the policy is chosen from: all of it comes from the driver, so tests can pass synthetic
// property tables.
struct MemoryPolicyInput {
  VkPhysicalDeviceType device_type = VK_PHYSICAL_DEVICE_TYPE_OTHER;
  VkPhysicalDeviceMemoryProperties memory{};
  uint32_t allowed_types = ~0u;            // memoryTypeBits of a tensor buffer
  std::vector<VkDeviceSize> heap_budgets;  // VK_EXT_memory_budget heapBudget per heap; empty: not supported
  MemoryMode mode = MemoryMode::Auto;
};

struct MemoryPolicy {
  MemoryMode mode = MemoryMode::Unified;  // Unified or Discrete: what Auto resolved to
  bool device_host_mapped = false;        // unified: the host maps tensor memory, no staging
  bool resizable_bar = false;             // a DEVICE_LOCAL|HOST_VISIBLE heap about as large as VRAM
  // Memory types per pool, best first; the later ones are the allocation fallback. Upload and
  // download are empty under the unified policy.
  std::vector<uint32_t> device_types, upload_types, download_types;
  std::string description;  // one line: the policy, the chosen types and the heaps
};

// Throws Error when the device has no admissible memory type for a pool.
MemoryPolicy choose_memory_policy(const MemoryPolicyInput& in);

// The size EPC-VK counts a device's memory as: its largest DEVICE_LOCAL heap (the largest heap
// when none is device-local), or that heap's budget when smaller. Device selection refuses
// devices below kMinDeviceMemory.
VkDeviceSize usable_device_memory(const VkPhysicalDeviceMemoryProperties& memory,
                                  const std::vector<VkDeviceSize>& heap_budgets);
constexpr VkDeviceSize kMinDeviceMemory = 256ull << 20;

// VK_EXT_memory_budget's heapBudget and heapUsage (empty when the device lacks the extension).
struct HeapBudgets {
  std::vector<VkDeviceSize> budget, usage;
};
HeapBudgets query_heap_budgets(VkPhysicalDevice pd);

// One sub-allocation; returns itself to the allocator when destroyed.
class Allocation {
 public:
  Allocation(const Allocation&) = delete;
  Allocation& operator=(const Allocation&) = delete;
  ~Allocation();

  VkBuffer buffer() const { return buffer_; }
  VkDeviceSize offset() const { return offset_; }
  VkDeviceSize size() const { return size_; }
  // Host pointer to the first byte, or nullptr when the pool is not host-mapped.
  void* mapped() const { return mapped_; }

  // A graph's activations start unbound (Allocator::unbound): no memory until the graph's
  // memory plan places them in an arena shared with tensors of disjoint lifetimes
  // (bind_shared), or gives them memory of their own (bind_alone: also on the first use of
  // their address before that, e.g. an upload).
  bool unbound() const { return state_ == State::Unbound; }
  bool shared() const { return state_ == State::Shared; }
  void bind_alone();
  void bind_shared(std::shared_ptr<Allocation> arena, VkDeviceSize offset);
  const std::string& what() const { return what_; }

 private:
  friend class Allocator;
  Allocation() = default;
  void bind_to(std::shared_ptr<Allocation> backing, VkDeviceSize offset);
  enum class State { Owned, Unbound, Alone, Shared };
  State state_ = State::Owned;
  class Allocator* owner_ = nullptr;
  MemoryKind kind_ = MemoryKind::Device;
  size_t block_ = 0;
  VkBuffer buffer_ = VK_NULL_HANDLE;
  VkDeviceSize offset_ = 0, size_ = 0;
  void* mapped_ = nullptr;
  std::shared_ptr<Allocation> backing_;  // the memory of a bound unbound allocation
  std::string what_;
};

struct MemoryStats {
  VkDeviceSize reserved = 0;  // bytes in VkDeviceMemory blocks
  VkDeviceSize in_use = 0;    // bytes handed out
  VkDeviceSize peak_in_use = 0;
  size_t blocks = 0;
};

struct AllocatorOptions {
  MemoryMode mode = MemoryMode::Auto;
  // Test hook: every heap counts as at most this many bytes, and the allocator never reserves
  // beyond it (0: the real sizes). Lets tests reach the out-of-memory paths on any device.
  VkDeviceSize heap_limit = 0;
};

class Allocator {
 public:
  explicit Allocator(Context& ctx, AllocatorOptions options = {});
  ~Allocator();
  Allocator(const Allocator&) = delete;
  Allocator& operator=(const Allocator&) = delete;

  // `what` names the tensor in error messages (out of memory, over the device limits).
  std::shared_ptr<Allocation> allocate(VkDeviceSize bytes, MemoryKind kind, const std::string& what);
  // Tensor memory bound later (see Allocation::unbound); checked against the limits now.
  std::shared_ptr<Allocation> unbound(VkDeviceSize bytes, const std::string& what);
  // Tensor memory that only sub-ranges of are bound, so not limited by maxStorageBufferRange;
  // at most max_arena_bytes().
  std::shared_ptr<Allocation> arena(VkDeviceSize bytes, const std::string& what);
  VkDeviceSize max_arena_bytes() const;
  // The largest tensor: one device allocation (maxMemoryAllocationSize). Ops bind tensors over
  // maxStorageBufferRange in slices (max_storage_binding in engine/recorder.hpp).
  VkDeviceSize max_tensor_bytes() const;
  // Reserves the first block of tensor memory now, so that a device that cannot allocate it
  // fails while the device is being chosen rather than at the first tensor.
  void reserve_first_block();

  // True under the unified policy: tensors are host-mapped (Tensor::host_ptr is non-null).
  const MemoryPolicy& policy() const { return policy_; }
  // One line for --list-devices: the policy, its memory types and the heaps.
  const std::string& describe() const { return policy_.description; }
  VkDeviceSize alignment() const { return alignment_; }
  MemoryStats stats(MemoryKind kind = MemoryKind::Device) const;
  void reset_peak();

 private:
  friend class Allocation;
  struct Block {
    VkDeviceMemory memory = VK_NULL_HANDLE;
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceSize size = 0;
    uint32_t type = 0;
    void* mapped = nullptr;
    std::map<VkDeviceSize, VkDeviceSize> free;  // offset -> size, coalesced
  };
  struct Pool {
    const char* name = "";
    std::vector<uint32_t> types;  // best first
    bool mapped = false;
    VkDeviceSize min_block = 0;
    std::vector<Block> blocks;
    MemoryStats stats;
  };

  void release(MemoryKind kind, size_t block, VkDeviceSize offset, VkDeviceSize size);
  void check_range(VkDeviceSize bytes, const std::string& what) const;
  std::shared_ptr<Allocation> place(VkDeviceSize bytes, MemoryKind kind, const std::string& what);
  size_t add_block(Pool& pool, VkDeviceSize min_size, const std::string& what);
  bool try_block(Pool& pool, uint32_t type, VkDeviceSize size, VkResult& result);
  Pool& pool(MemoryKind kind);
  const Pool& pool(MemoryKind kind) const;
  VkDeviceSize reserved_in_heap(uint32_t heap) const;

  Context& ctx_;
  AllocatorOptions options_;
  VkPhysicalDeviceMemoryProperties memory_{};
  MemoryPolicy policy_;
  mutable std::mutex mutex_;
  Pool device_, upload_, download_;
  VkDeviceSize alignment_ = 16;
  VkDeviceSize max_allocation_ = 0;
};

}  // namespace epc
