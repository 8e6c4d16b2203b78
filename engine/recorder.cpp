#include "engine/recorder.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>

#include "engine/context.hpp"
#include "engine/error.hpp"
#include "engine/format.hpp"
#include "engine/kernel.hpp"
#include "engine/memory.hpp"

namespace epc {
namespace {

constexpr uint32_t kSetsPerPool = 256;
constexpr uint32_t kMaxBindings = 16;
constexpr uint32_t kQueriesPerPool = 1024;
static_assert(kMaxPushConstantBytes == 128, "Recorder::Command holds 128 bytes of push constants");

VkFormat vk_format(TexelFormat f) {
  return f == TexelFormat::RGBA32F ? VK_FORMAT_R32G32B32A32_SFLOAT : VK_FORMAT_R32_SFLOAT;
}
VkDeviceSize texel_bytes(TexelFormat f) { return f == TexelFormat::RGBA32F ? 16 : 4; }

}  // namespace

bool texel_buffer_fits(const Context& ctx, const Tensor& t, TexelFormat format) {
  if (format == TexelFormat::None || !t.defined()) return false;
  const auto& lim = ctx.limits();
  const VkDeviceSize tb = texel_bytes(format);
  VkDeviceSize max_texels = lim.maxTexelBufferElements;
  if (const char* s = std::getenv("EPC_MAX_TEXEL_ELEMENTS"); s && *s)  // tests: the fallbacks at small sizes
    max_texels = std::min<VkDeviceSize>(max_texels, std::strtoull(s, nullptr, 10));
  return t.offset_in_storage() % lim.minTexelBufferOffsetAlignment == 0 && t.bytes() % tb == 0 && t.bytes() > 0 &&
         t.bytes() / tb <= max_texels;
}

VkDeviceSize max_storage_binding(const Context& ctx) {
  VkDeviceSize range = ctx.limits().maxStorageBufferRange;
  if (const char* s = std::getenv("EPC_MAX_STORAGE_RANGE"); s && *s)
    range = std::min<VkDeviceSize>(range, std::strtoull(s, nullptr, 10));
  return range;
}

Recorder::Recorder(Context& ctx, RecorderOptions options) : ctx_(ctx), options_(options) {
  if (options_.profile && !ctx.timestamps_supported())
    throw Error("profiling requested but '" + ctx.info().name + "' has no timestamp queries on its compute queue");
  VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  ai.commandPool = ctx.command_pool();
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  vk_check(vkAllocateCommandBuffers(ctx.device(), &ai, &cmd_), "vkAllocateCommandBuffers");
  VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  vk_check(vkCreateFence(ctx.device(), &fci, nullptr, &fence_), "vkCreateFence");
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  vk_check(vkBeginCommandBuffer(cmd_, &bi), "vkBeginCommandBuffer");
}

Recorder::~Recorder() {
  if (in_flight_) vkWaitForFences(ctx_.device(), 1, &fence_, VK_TRUE, UINT64_MAX);
  if (!finished_) vkEndCommandBuffer(cmd_);
  vkFreeCommandBuffers(ctx_.device(), ctx_.command_pool(), 1, &cmd_);
  vkDestroyFence(ctx_.device(), fence_, nullptr);
  for (auto p : pools_) vkDestroyDescriptorPool(ctx_.device(), p, nullptr);
  for (auto& [key, v] : views_) vkDestroyBufferView(ctx_.device(), v, nullptr);
  for (auto q : query_pools_) vkDestroyQueryPool(ctx_.device(), q, nullptr);
}

void Recorder::require_recording(const std::string& op) const {
  if (finished_) throw Error(op + ": the recording is finished; record a new step instead");
  if (poisoned()) throw Error(op + ": the recording is unusable (" + poison_reason_ + ")");
}

void Recorder::require_unshared(const std::string& op, const Tensor& t) const {
  if (t.impl()->storage && t.impl()->storage->shared())
    throw Error(op + ": tensor '" + t.name() +
                "' is an intermediate of a finished graph, its memory reused by other tensors there; fetch() it or "
                "keep a handle to it while that graph is recorded to use it elsewhere");
}

void Recorder::require_transfer_tensor(const std::string& op, const char* command, const Tensor& t) const {
  if (!t.defined()) throw Error(op + ": " + command + " of an undefined tensor");
  if (!t.impl()->storage) throw Error(op + ": tensor '" + t.name() + "' has no storage");
  require_unshared(op, t);
}

void Recorder::poison(const std::string& why) {
  if (poison_reason_.empty()) poison_reason_ = why;
}

bool Recorder::Pending::add(const std::vector<Use>& uses) {
  auto overlaps = [](const Range& a, const Range& b) {
    return a.buffer == b.buffer && a.unbound == b.unbound && a.begin < b.end && b.begin < a.end;
  };
  bool hazard = false;
  for (const Use& u : uses) {
    for (const Range& w : writes) hazard |= overlaps(u.range, w);  // RAW and WAW
    if (u.write)
      for (const Range& r : reads) hazard |= overlaps(u.range, r);  // WAR
    if (hazard) break;
  }
  if (hazard) {
    reads.clear();
    writes.clear();
  }
  for (const Use& u : uses) (u.write ? writes : reads).push_back(u.range);
  return hazard;
}

std::vector<Recorder::Use> Recorder::uses(const Command& c, bool bind) const {
  auto range = [bind](const Tensor& t, VkDeviceSize at, VkDeviceSize bytes) -> Range {
    const Allocation* s = t.impl()->storage.get();
    if (!bind && s->unbound()) return {VK_NULL_HANDLE, s, t.offset_in_storage() + at, t.offset_in_storage() + at + bytes};
    return {t.buffer(), nullptr, t.offset() + at, t.offset() + at + bytes};
  };
  std::vector<Use> out;
  if (c.pipeline) {
    for (const Binding& b : c.bindings) {
      const Range r = range(b.tensor, 0, b.tensor.bytes());
      if (b.access != Access::Write) out.push_back({r, false});
      if (b.access != Access::Read) out.push_back({r, true});
    }
  } else if (c.fill) {
    out.push_back({range(c.bindings[0].tensor, 0, c.bytes), true});
  } else if (!c.bindings.empty()) {
    out.push_back({range(c.bindings[0].tensor, c.src_offset, c.bytes), false});
    out.push_back({range(c.bindings[1].tensor, c.dst_offset, c.bytes), true});
  } else {
    out.push_back({{c.src, nullptr, c.src_offset, c.src_offset + c.bytes}, false});
    out.push_back({{c.dst, nullptr, c.dst_offset, c.dst_offset + c.bytes}, true});
  }
  return out;
}

std::vector<size_t> Recorder::barrier_points() const {
  Pending pending;
  std::vector<size_t> out;
  for (size_t i = 0; i < commands_.size(); ++i)
    if (pending.add(uses(commands_[i], false))) out.push_back(i);
  return out;
}

void Recorder::barrier_if_needed(const std::vector<Use>& uses) {
  if (!pending_.add(uses)) return;
  VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  mb.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_READ_BIT |
                     VK_ACCESS_TRANSFER_WRITE_BIT;
  const VkPipelineStageFlags stages = VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT;
  vkCmdPipelineBarrier(cmd_, stages, stages, 0, 1, &mb, 0, nullptr, 0, nullptr);
  ++barriers_;
}

VkDescriptorSet Recorder::allocate_set(VkDescriptorSetLayout layout, uint32_t bindings) {
  if (bindings > kMaxBindings) throw Error("a kernel may bind at most " + std::to_string(kMaxBindings) + " buffers");
  if (sets_left_in_pool_ == 0) {
    const VkDescriptorPoolSize sizes[] = {{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, kSetsPerPool * kMaxBindings},
                                          {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, kSetsPerPool * kMaxBindings},
                                          {VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, kSetsPerPool * kMaxBindings}};
    VkDescriptorPoolCreateInfo ci{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
    ci.maxSets = kSetsPerPool;
    ci.poolSizeCount = 3;
    ci.pPoolSizes = sizes;
    VkDescriptorPool pool;
    vk_check(vkCreateDescriptorPool(ctx_.device(), &ci, nullptr, &pool), "vkCreateDescriptorPool");
    pools_.push_back(pool);
    sets_left_in_pool_ = kSetsPerPool;
  }
  VkDescriptorSetAllocateInfo ai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
  ai.descriptorPool = pools_.back();
  ai.descriptorSetCount = 1;
  ai.pSetLayouts = &layout;
  VkDescriptorSet set;
  vk_check(vkAllocateDescriptorSets(ctx_.device(), &ai, &set), "vkAllocateDescriptorSets");
  --sets_left_in_pool_;
  return set;
}

VkBufferView Recorder::buffer_view(const Tensor& t, TexelFormat format) {
  const auto key = std::make_tuple(t.buffer(), t.offset(), t.bytes(), int(format));
  if (auto it = views_.find(key); it != views_.end()) return it->second;
  VkBufferViewCreateInfo ci{VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO};
  ci.buffer = t.buffer();
  ci.format = vk_format(format);
  ci.offset = t.offset();
  ci.range = t.bytes();
  VkBufferView v;
  vk_check(vkCreateBufferView(ctx_.device(), &ci, nullptr, &v), "vkCreateBufferView");
  return views_[key] = v;
}

void Recorder::timestamp(bool before, const std::string& op, OpCost cost) {
  if (!options_.profile) return;
  if (before) {
    if (queries_used_ % kQueriesPerPool == 0) {
      VkQueryPoolCreateInfo ci{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
      ci.queryType = VK_QUERY_TYPE_TIMESTAMP;
      ci.queryCount = kQueriesPerPool;
      VkQueryPool qp;
      vk_check(vkCreateQueryPool(ctx_.device(), &ci, nullptr, &qp), "vkCreateQueryPool");
      query_pools_.push_back(qp);
      // Reset inside the command buffer so that every replay starts from clean queries.
      vkCmdResetQueryPool(cmd_, qp, 0, kQueriesPerPool);
    }
    timed_.push_back({op, cost});
  }
  const uint32_t q = queries_used_++;
  vkCmdWriteTimestamp(cmd_, before ? VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT : VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT,
                      query_pools_[q / kQueriesPerPool], q % kQueriesPerPool);
}

void Recorder::dispatch(const std::string& op, const Kernel& kernel, const std::vector<Binding>& bindings,
                        const void* push, uint32_t push_bytes, std::array<uint32_t, 3> groups, OpCost cost) {
  require_recording(op);
  if (bindings.size() != kernel.bindings)
    throw Error(op + ": kernel '" + kernel.shader + "' has " + std::to_string(kernel.bindings) + " bindings, got " +
                std::to_string(bindings.size()));
  if (push_bytes > kMaxPushConstantBytes) throw Error(op + ": push constants over 128 bytes");
  const auto& lim = ctx_.limits();
  for (int i = 0; i < 3; ++i)
    if (groups[i] == 0 || groups[i] > lim.maxComputeWorkGroupCount[i])
      throw Error(op + ": workgroup count " + std::to_string(groups[i]) + " in dimension " + std::to_string(i) +
                  " outside 1.." + std::to_string(lim.maxComputeWorkGroupCount[i]));
  for (size_t i = 0; i < bindings.size(); ++i) {
    const Tensor& t = bindings[i].tensor;
    if (!t.defined()) throw Error(op + ": binding " + std::to_string(i) + " is an undefined tensor");
    if (!t.impl()->storage) throw Error(op + ": tensor '" + t.name() + "' has no storage");
    require_unshared(op, t);
    // The barriers follow the declared accesses, synchronization validation the shader's: a
    // writable binding declared Read would lose the barrier before the next reader of the tensor
    // (unless another binding of this dispatch declares the same tensor written).
    auto written_elsewhere = [&] {
      for (const Binding& o : bindings)
        if (o.access != Access::Read && o.tensor.impl() == t.impl()) return true;
      return false;
    };
    if (bindings[i].access == Access::Read && ((kernel.writable_bindings >> i) & 1u) && !written_elsewhere())
      throw Error(op + ": binding " + std::to_string(i) + " ('" + t.name() + "') of kernel '" + kernel.shader +
                  "' is declared Read, but the shader can write it (not readonly); declare it Write or ReadWrite, "
                  "or bind a tensor the op writes anyway");
    const VkDeviceSize off = t.offset_in_storage();
    const bool uniform_texel = (kernel.texel_bindings >> i) & 1u, storage_texel = (kernel.image_bindings >> i) & 1u;
    const TexelFormat tf = bindings[i].texel;
    if ((uniform_texel || storage_texel) != (tf != TexelFormat::None))
      throw Error(op + ": binding " + std::to_string(i) + " ('" + t.name() + "') of kernel '" + kernel.shader + "' is " +
                  (tf == TexelFormat::None ? "a texel buffer but was given no texel format"
                                           : "a storage buffer but was given a texel format"));
    if (tf != TexelFormat::None) {
      if (uniform_texel && bindings[i].access != Access::Read)
        throw Error(op + ": binding " + std::to_string(i) + " ('" + t.name() + "') is a uniform texel buffer: read-only");
      if (!texel_buffer_fits(ctx_, t, tf))
        throw Error(op + ": tensor '" + t.name() + "' (" + std::to_string(t.bytes()) + " bytes at byte " + std::to_string(off) +
                    " of its storage) cannot be bound as a texel buffer (alignment " +
                    std::to_string(lim.minTexelBufferOffsetAlignment) +
                    ", at most maxTexelBufferElements = " + std::to_string(lim.maxTexelBufferElements) + " texels)");
    } else if (off % lim.minStorageBufferOffsetAlignment != 0) {
      throw Error(op + ": tensor '" + t.name() + "' starts at byte " + std::to_string(off) +
                  " of its storage, not a multiple of minStorageBufferOffsetAlignment");
    } else if (t.bytes() > max_storage_binding(ctx_)) {
      throw BindingRangeError(op + ": tensor '" + t.name() + "' " + t.shape().str() + " (" + format_bytes(t.bytes()) +
                              ") is larger than one storage binding may be on this device (maxStorageBufferRange " +
                              format_bytes(max_storage_binding(ctx_)) +
                              "), and this op binds it whole; a smaller batch or image size avoids it");
    }
  }
  Command c;
  c.op = op;
  c.pipeline = kernel.pipeline;
  c.layout = kernel.layout;
  c.set_layout = kernel.set_layout;
  c.image_bindings = kernel.image_bindings;
  c.bindings = bindings;
  if (push_bytes) std::memcpy(c.push.data(), push, push_bytes);  // all 128 bytes are pushed, the rest zero
  c.groups = groups;
  c.cost = cost;
  commands_.push_back(std::move(c));
  ++dispatches_;
}

void Recorder::copy(const std::string& op, VkBuffer src, VkDeviceSize src_offset, VkBuffer dst,
                    VkDeviceSize dst_offset, VkDeviceSize bytes) {
  require_recording(op);
  Command c;
  c.op = op;
  c.src = src;
  c.dst = dst;
  c.src_offset = src_offset;
  c.dst_offset = dst_offset;
  c.bytes = bytes;
  c.cost = {0, 2.0 * double(bytes)};
  commands_.push_back(std::move(c));
}

void Recorder::copy(const std::string& op, const Tensor& src, VkDeviceSize src_at, const Tensor& dst,
                    VkDeviceSize dst_at, VkDeviceSize bytes) {
  require_recording(op);
  for (const auto& [t, at] : {std::pair{&src, src_at}, std::pair{&dst, dst_at}}) {
    require_transfer_tensor(op, "copy", *t);
    if (at + bytes > t->bytes())
      throw Error(op + ": bytes [" + std::to_string(at) + ", " + std::to_string(at + bytes) + ") outside tensor '" +
                  t->name() + "' of " + std::to_string(t->bytes()));
  }
  Command c;
  c.op = op;
  c.bindings = {{src, Access::Read}, {dst, Access::Write}};
  c.src_offset = src_at;
  c.dst_offset = dst_at;
  c.bytes = bytes;
  c.cost = {0, 2.0 * double(bytes)};
  commands_.push_back(std::move(c));
}

void Recorder::fill(const std::string& op, const Tensor& dst, uint32_t word) {
  require_recording(op);
  require_transfer_tensor(op, "fill", dst);
  if (dst.bytes() % 4 != 0) throw Error(op + ": tensor '" + dst.name() + "' is not a whole number of 32-bit words");
  Command c;
  c.op = op;
  c.bindings = {{dst, Access::Write}};
  c.bytes = dst.bytes();
  c.fill = true;
  c.word = word;
  c.cost = {0, double(dst.bytes())};
  commands_.push_back(std::move(c));
}

void Recorder::for_each_binding(const std::function<void(size_t command, const Binding&)>& f) const {
  for (size_t i = 0; i < commands_.size(); ++i)
    for (const Binding& b : commands_[i].bindings) f(i, b);
}

void Recorder::emit_dispatch(const Command& c) {
  const auto& bindings = c.bindings;
  std::vector<VkDescriptorBufferInfo> infos(bindings.size());
  std::vector<VkBufferView> views(bindings.size(), VK_NULL_HANDLE);
  for (size_t i = 0; i < bindings.size(); ++i) {
    const Tensor& t = bindings[i].tensor;
    infos[i] = {t.buffer(), t.offset(), t.bytes()};
    if (bindings[i].texel != TexelFormat::None) views[i] = buffer_view(t, bindings[i].texel);  // cached; owned by the recording
  }
  VkDescriptorSet set = allocate_set(c.set_layout, uint32_t(bindings.size()));
  std::vector<VkWriteDescriptorSet> writes(bindings.size());
  for (size_t i = 0; i < bindings.size(); ++i) {
    writes[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    writes[i].dstSet = set;
    writes[i].dstBinding = uint32_t(i);
    writes[i].descriptorCount = 1;
    if (bindings[i].texel != TexelFormat::None) {
      writes[i].descriptorType = (c.image_bindings >> i) & 1u ? VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER
                                                                  : VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;
      writes[i].pTexelBufferView = &views[i];
    } else {
      writes[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
      writes[i].pBufferInfo = &infos[i];
    }
  }
  vkUpdateDescriptorSets(ctx_.device(), uint32_t(writes.size()), writes.data(), 0, nullptr);
  barrier_if_needed(uses(c, true));
  timestamp(true, c.op, c.cost);
  vkCmdBindPipeline(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, c.pipeline);
  vkCmdBindDescriptorSets(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, c.layout, 0, 1, &set, 0, nullptr);
  // The layout declares 128 bytes; push all of them so that no byte a shader reads is unset.
  vkCmdPushConstants(cmd_, c.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, kMaxPushConstantBytes, c.push.data());
  vkCmdDispatch(cmd_, c.groups[0], c.groups[1], c.groups[2]);
  timestamp(false, c.op, c.cost);
}

void Recorder::emit_copy(const Command& c) {
  const std::vector<Use> u = uses(c, true);
  barrier_if_needed(u);
  timestamp(true, c.op, c.cost);
  VkBufferCopy region{u[0].range.begin, u[1].range.begin, c.bytes};
  vkCmdCopyBuffer(cmd_, u[0].range.buffer, u[1].range.buffer, 1, &region);
  timestamp(false, c.op, c.cost);
}

void Recorder::emit_fill(const Command& c) {
  const std::vector<Use> u = uses(c, true);
  barrier_if_needed(u);
  timestamp(true, c.op, c.cost);
  if (c.bytes > 0) vkCmdFillBuffer(cmd_, u[0].range.buffer, u[0].range.begin, c.bytes, c.word);
  timestamp(false, c.op, c.cost);
}

void Recorder::finish() {
  require_recording("finish");
  try {
    for (const Command& c : commands_) c.pipeline ? emit_dispatch(c) : c.fill ? emit_fill(c) : emit_copy(c);
  } catch (const std::exception& e) {
    poison(std::string("writing the command buffer failed: ") + e.what());
    throw;
  }
  VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  mb.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
  vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                       VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &mb, 0, nullptr, 0, nullptr);
  vk_check(vkEndCommandBuffer(cmd_), "vkEndCommandBuffer");
  finished_ = true;
}

void Recorder::submit() {
  if (poisoned()) throw Error("cannot replay: the recording is unusable (" + poison_reason_ + ")");
  if (!finished_) finish();
  if (in_flight_) wait();
  vk_check(vkResetFences(ctx_.device(), 1, &fence_), "vkResetFences");
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cmd_;
  vk_check(vkQueueSubmit(ctx_.queue(), 1, &si, fence_), "vkQueueSubmit");
  in_flight_ = true;
}

void Recorder::wait() {
  if (!in_flight_) return;
  in_flight_ = false;
  vk_check(vkWaitForFences(ctx_.device(), 1, &fence_, VK_TRUE, UINT64_MAX), "vkWaitForFences");
  if (!options_.profile || queries_used_ == 0) return;
  std::vector<uint64_t> ticks(queries_used_);
  for (size_t p = 0; p < query_pools_.size(); ++p) {
    const uint32_t first = uint32_t(p) * kQueriesPerPool;
    const uint32_t n = std::min(kQueriesPerPool, queries_used_ - first);
    vk_check(vkGetQueryPoolResults(ctx_.device(), query_pools_[p], 0, n, n * sizeof(uint64_t), ticks.data() + first,
                                   sizeof(uint64_t), VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
             "vkGetQueryPoolResults");
  }
  const double ns_per_tick = ctx_.limits().timestampPeriod;
  last_ms_.assign(timed_.size(), 0.0);
  for (size_t i = 0; i < timed_.size(); ++i)
    last_ms_[i] = double(ticks[2 * i + 1] - ticks[2 * i]) * ns_per_tick * 1e-6;
}

std::vector<OpProfile> Recorder::profile() const {
  std::vector<OpProfile> rows;
  std::map<std::string, size_t> index;
  for (size_t i = 0; i < timed_.size() && i < last_ms_.size(); ++i) {
    auto [it, fresh] = index.emplace(timed_[i].op, rows.size());
    if (fresh) rows.push_back({timed_[i].op});
    OpProfile& r = rows[it->second];
    ++r.calls;
    r.ms += last_ms_[i];
    r.flops += timed_[i].cost.flops;
    r.bytes += timed_[i].cost.bytes;
  }
  return rows;
}

std::string Recorder::format_profile(const std::vector<OpProfile>& rows) {
  std::string out;
  char line[256];
  std::snprintf(line, sizeof line, "%-32s %6s %10s %10s %10s\n", "op", "calls", "ms", "GFLOP/s", "GB/s");
  out += line;
  double total = 0;
  for (const auto& r : rows) {
    const double s = r.ms * 1e-3;
    std::snprintf(line, sizeof line, "%-32s %6zu %10.3f %10.2f %10.2f\n", r.op.c_str(), r.calls, r.ms,
                  s > 0 ? r.flops / s * 1e-9 : 0.0, s > 0 ? r.bytes / s * 1e-9 : 0.0);
    out += line;
    total += r.ms;
  }
  std::snprintf(line, sizeof line, "%-32s %6s %10.3f\n", "total", "", total);
  return out + line;
}

}  // namespace epc
