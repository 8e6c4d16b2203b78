#pragma once
// Recorder: records dispatches and copies into one reusable command buffer. Commands are
// checked when recorded and written into the command buffer by finish(), once every tensor
// has its memory (a graph binds its activations by liveness first, docs/engine.md). It knows
// which buffer ranges each command reads and writes, and puts a barrier in only where a
// command touches a range in a conflicting way (read-after-write, write-after-read,
// write-after-write) since the last barrier; ranges are the bound memory, so tensors sharing
// memory are ordered too. Finished, the command buffer is replayed as often as wanted; with
// profiling on, each dispatch is bracketed by timestamp queries.
#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <tuple>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

#include "engine/tensor.hpp"

namespace epc {

class Context;
struct Kernel;

enum class Access { Read, Write, ReadWrite };

// How a binding reaches the shader: a storage buffer (the default), or a texel buffer of
// 32-bit floats (R32_SFLOAT: texel i is float i of the tensor) or of vec4s
// (R32G32B32A32_SFLOAT: texel i is floats 4i .. 4i+3). A read-only texel binding is a uniform
// texel buffer (`uniform samplerBuffer`, texelFetch; the kernel's texel_bindings mask), a
// written one a storage texel buffer (`imageBuffer`, imageStore; the image_bindings mask).
// The recorder creates (and owns) the VkBufferView over the tensor's range.
enum class TexelFormat { None, R32F, RGBA32F };

struct Binding {
  Tensor tensor;
  Access access = Access::Read;
  TexelFormat texel = TexelFormat::None;
};

// Whether `t` can be bound as a texel buffer of `format` on this device: its byte offset is a
// multiple of minTexelBufferOffsetAlignment, its size a whole number of texels, and the texel
// count at most maxTexelBufferElements (the spec guarantees only 65536; EPC_MAX_TEXEL_ELEMENTS
// lowers it, for tests of the fallbacks). Ops that use texel buffers keep a storage-buffer path
// for the tensors that fail this.
bool texel_buffer_fits(const Context& ctx, const Tensor& t, TexelFormat format);

// The most bytes one storage-buffer binding may span: maxStorageBufferRange (128 MiB on
// lavapipe, 4 GiB on most GPUs), lowered by EPC_MAX_STORAGE_RANGE (tests: the slicing paths at
// small sizes). Tensors may be larger (up to Allocator::max_tensor_bytes); ops that meet them
// bind them in slices (conv2d: along the batch), and a dispatch that binds more than this
// throws BindingRangeError.
VkDeviceSize max_storage_binding(const Context& ctx);

// What one dispatch computes and moves, for the profiler's GFLOP/s and GB/s.
struct OpCost {
  double flops = 0;
  double bytes = 0;
};

struct OpProfile {
  std::string op;
  size_t calls = 0;
  double ms = 0;  // sum over calls, last replay
  double flops = 0, bytes = 0;
};

struct RecorderOptions {
  bool profile = false;
};

class Recorder {
 public:
  Recorder(Context& ctx, RecorderOptions options = {});
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // Bindings go to descriptor bindings 0..n-1 in order; push is copied (<= 128 bytes).
  void dispatch(const std::string& op, const Kernel& kernel, const std::vector<Binding>& bindings,
                const void* push, uint32_t push_bytes, std::array<uint32_t, 3> groups, OpCost cost = {});
  template <class Push>
  void dispatch(const std::string& op, const Kernel& kernel, const std::vector<Binding>& bindings,
                const Push& push, std::array<uint32_t, 3> groups, OpCost cost = {}) {
    static_assert(sizeof(Push) <= 128, "push constants are limited to 128 bytes");
    dispatch(op, kernel, bindings, &push, uint32_t(sizeof(Push)), groups, cost);
  }
  // Buffer-to-buffer copy (uploads from staging, downloads to staging), hazard-tracked.
  void copy(const std::string& op, VkBuffer src, VkDeviceSize src_offset, VkBuffer dst, VkDeviceSize dst_offset,
            VkDeviceSize bytes);
  // The same between byte ranges of two tensors (offsets from each tensor's first byte); their
  // addresses are taken at finish(), so that a graph can plan their memory first.
  void copy(const std::string& op, const Tensor& src, VkDeviceSize src_at, const Tensor& dst, VkDeviceSize dst_at,
            VkDeviceSize bytes);

  // Fills a tensor with a 32-bit word (vkCmdFillBuffer: a transfer command, on lavapipe a fill on
  // the queue's thread that wakes no worker, unlike a dispatch), hazard-tracked.
  void fill(const std::string& op, const Tensor& dst, uint32_t word);

  // Writes the commands into the command buffer and ends it (with the barrier that makes
  // results visible to the host).
  void finish();
  // Every tensor binding recorded so far, with the index of its command, in recording order.
  void for_each_binding(const std::function<void(size_t command, const Binding&)>& f) const;
  // The commands that would get a barrier in front of them with the memory bound so far (each
  // unbound storage a space of its own), ascending. A graph that lets tensors share bytes only
  // across these barriers adds none (Graph::finish).
  std::vector<size_t> barrier_points() const;
  bool finished() const { return finished_; }
  // Marks the recording unusable: a failure happened part-way through recording an op.
  void poison(const std::string& why);
  bool poisoned() const { return !poison_reason_.empty(); }

  void submit();  // replays the command buffer; returns at once
  void wait();    // waits for the last submit; reads the profile when profiling
  void run() { submit(); wait(); }
  bool in_flight() const { return in_flight_; }

  size_t dispatch_count() const { return dispatches_; }
  size_t barrier_count() const { return barriers_; }  // placed by finish()
  size_t command_count() const { return commands_.size(); }
  // Per-op times of the last replay, in order of first appearance; empty unless profiling.
  std::vector<OpProfile> profile() const;
  static std::string format_profile(const std::vector<OpProfile>& rows);

 private:
  // A byte range of a buffer, or of an unbound storage (a space of its own until it is bound).
  struct Range {
    VkBuffer buffer;             // null for an unbound storage
    const Allocation* unbound;  // null for a buffer
    VkDeviceSize begin, end;
  };
  struct Use {
    Range range;
    bool write;
  };
  // The ranges read and written since the last barrier.
  struct Pending {
    std::vector<Range> reads, writes;
    // Adds a command's uses; true when they conflict with pending ones, so that a barrier goes
    // in front of the command (and the earlier uses are no longer pending).
    bool add(const std::vector<Use>& uses);
  };
  // One recorded command: a dispatch (pipeline set), a fill of a tensor (`fill`, one binding), a
  // copy between tensors (two bindings, offsets from their first bytes) or between raw buffer
  // ranges. The kernel's handles, not the Kernel: ops may pass copies that die before finish().
  struct Command {
    std::string op;
    VkPipeline pipeline = VK_NULL_HANDLE;
    VkPipelineLayout layout = VK_NULL_HANDLE;
    VkDescriptorSetLayout set_layout = VK_NULL_HANDLE;
    uint32_t image_bindings = 0;
    std::vector<Binding> bindings;
    std::array<uint8_t, 128> push{};
    std::array<uint32_t, 3> groups{};
    OpCost cost;
    VkBuffer src = VK_NULL_HANDLE, dst = VK_NULL_HANDLE;
    VkDeviceSize src_offset = 0, dst_offset = 0, bytes = 0;
    bool fill = false;
    uint32_t word = 0;  // fill: the value
  };
  void require_recording(const std::string& op) const;
  void require_unshared(const std::string& op, const Tensor& t) const;
  // A copy's or fill's tensor: defined, with storage, not an intermediate of a finished graph.
  void require_transfer_tensor(const std::string& op, const char* command, const Tensor& t) const;
  // What a command reads and writes; unbound storages as their own spaces unless `bind`.
  std::vector<Use> uses(const Command& c, bool bind) const;
  void barrier_if_needed(const std::vector<Use>& uses);
  VkDescriptorSet allocate_set(VkDescriptorSetLayout layout, uint32_t bindings);
  void timestamp(bool before, const std::string& op, OpCost cost);
  void emit_dispatch(const Command& c);
  void emit_copy(const Command& c);
  void emit_fill(const Command& c);

  Context& ctx_;
  RecorderOptions options_;
  VkCommandBuffer cmd_ = VK_NULL_HANDLE;
  VkFence fence_ = VK_NULL_HANDLE;
  std::vector<VkDescriptorPool> pools_;
  uint32_t sets_left_in_pool_ = 0;
  std::vector<Command> commands_;  // kept with the recording: they hold the tensors it touches
  Pending pending_;
  size_t dispatches_ = 0, barriers_ = 0;
  bool finished_ = false, in_flight_ = false;
  std::string poison_reason_;
  // Buffer views of texel bindings, one per (buffer, offset, range, format), destroyed with
  // the recording.
  std::map<std::tuple<VkBuffer, VkDeviceSize, VkDeviceSize, int>, VkBufferView> views_;
  VkBufferView buffer_view(const Tensor& t, TexelFormat format);

  struct Timed {
    std::string op;
    OpCost cost;
  };
  std::vector<VkQueryPool> query_pools_;
  uint32_t queries_used_ = 0;
  std::vector<Timed> timed_;
  std::vector<double> last_ms_;
};

}  // namespace epc
