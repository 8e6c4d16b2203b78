#include "engine/kernel.hpp"

#include <algorithm>
#include <cstdlib>
#include <unistd.h>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <span>
#include <sstream>

#include "engine/context.hpp"
#include "engine/error.hpp"
#include "engine/shader_registry.hpp"

namespace epc {
namespace {

// File = magic, payload size, FNV-1a of the payload, then the driver's cache blob. Anything
// that does not check out is ignored, so a torn or corrupted file never reaches the driver.
constexpr char kMagic[8] = {'E', 'P', 'C', 'P', 'C', 'A', 'C', '1'};

uint64_t fnv1a(const std::vector<char>& data) {
  uint64_t h = 1469598103934665603ull;
  for (char c : data) h = (h ^ uint8_t(c)) * 1099511628211ull;
  return h;
}

std::string hex_uuid(const uint8_t* u) {
  static const char* d = "0123456789abcdef";
  std::string s;
  for (uint32_t i = 0; i < VK_UUID_SIZE; ++i) { s += d[u[i] >> 4]; s += d[u[i] & 15]; }
  return s;
}

// What pipeline creation and the recorder need from a SPIR-V module: 1 + the highest SpecId
// (0 without specialization constants), and which bindings of set 0 the shader can write.
// Writable is what synchronization validation assumes: a storage buffer or storage texel buffer
// not declared readonly (NonWritable on the variable or on every member of its block),
// whether or not a specialization constant removes the store.
struct ShaderInterface {
  uint32_t spec_constants = 0;
  uint32_t writable_bindings = 0;  // bit i: binding i
};
ShaderInterface shader_interface(std::span<const uint32_t> words) {
  enum : uint32_t { kOpTypeImage = 25, kOpTypeStruct = 30, kOpTypePointer = 32, kOpVariable = 59 };
  enum : uint32_t { kOpDecorate = 71, kOpMemberDecorate = 72 };
  enum : uint32_t { kSpecId = 1, kBufferBlock = 3, kNonWritable = 24, kBinding = 33, kDescriptorSet = 34 };
  enum : uint32_t { kStorageUniform = 2, kStorageBuffer = 12 };
  ShaderInterface out;
  std::map<uint32_t, uint32_t> binding, set, struct_members, pointee;
  std::map<uint32_t, std::set<uint32_t>> nonwritable_members;
  std::set<uint32_t> nonwritable, buffer_block, storage_image;
  struct Variable {
    uint32_t id, pointer_type, storage;
  };
  std::vector<Variable> variables;
  for (size_t i = 5; i < words.size();) {  // 5 header words, then instructions
    const uint32_t length = words[i] >> 16, opcode = words[i] & 0xffffu;
    if (length == 0 || i + length > words.size()) break;
    const uint32_t* w = &words[i];
    if (opcode == kOpDecorate && length >= 3) {
      const uint32_t id = w[1], d = w[2];
      if (d == kSpecId && length >= 4) out.spec_constants = std::max(out.spec_constants, w[3] + 1);
      if (d == kBinding && length >= 4) binding[id] = w[3];
      if (d == kDescriptorSet && length >= 4) set[id] = w[3];
      if (d == kNonWritable) nonwritable.insert(id);
      if (d == kBufferBlock) buffer_block.insert(id);
    } else if (opcode == kOpMemberDecorate && length >= 4 && w[3] == kNonWritable) {
      nonwritable_members[w[1]].insert(w[2]);
    } else if (opcode == kOpTypeStruct && length >= 2) {
      struct_members[w[1]] = length - 2;
    } else if (opcode == kOpTypeImage && length >= 9) {
      if (w[7] == 2) storage_image.insert(w[1]);  // Sampled = 2: a storage image (imageBuffer)
    } else if (opcode == kOpTypePointer && length >= 4) {
      pointee[w[1]] = w[3];
    } else if (opcode == kOpVariable && length >= 4) {
      variables.push_back({w[2], w[1], w[3]});
    }
    i += length;
  }
  for (const auto& [id, type, storage] : variables) {
    const auto b = binding.find(id);
    if (const auto st = set.find(id); b == binding.end() || b->second >= 32 || (st != set.end() && st->second != 0))
      continue;
    const auto p = pointee.find(type);
    if (p == pointee.end()) continue;
    const uint32_t t = p->second;
    bool writable = false;
    if (const auto m = struct_members.find(t); m != struct_members.end()) {
      // A block in StorageBuffer, or in Uniform with BufferBlock (SPIR-V 1.0's storage buffer);
      // a plain uniform block (not used here) is read-only either way.
      const bool buffer = storage == kStorageBuffer || (storage == kStorageUniform && buffer_block.count(t));
      writable = buffer && !nonwritable.count(id) && nonwritable_members[t].size() < m->second;
    } else if (storage_image.count(t)) {
      writable = !nonwritable.count(id);
    }
    if (writable) out.writable_bindings |= 1u << b->second;
  }
  return out;
}

}  // namespace

std::filesystem::path KernelCache::default_cache_dir() {
  if (const char* d = std::getenv("EPC_CACHE_DIR"); d && *d) return d;
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return std::filesystem::path(x) / "epc";
  if (const char* h = std::getenv("HOME"); h && *h) return std::filesystem::path(h) / ".cache" / "epc";
  return std::filesystem::temp_directory_path() / "epc-cache";
}

KernelCache::KernelCache(Context& ctx) : ctx_(ctx) {
  const auto& p = ctx.properties();
  cache_file_ = default_cache_dir() / ("pipelines-" + hex_uuid(p.pipelineCacheUUID) + "-" +
                                       std::to_string(p.vendorID) + "-" + std::to_string(p.deviceID) + ".bin");
  std::vector<char> blob;
  if (std::ifstream in{cache_file_, std::ios::binary}) {
    std::vector<char> file((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    uint64_t size = 0, hash = 0;
    if (file.size() < 24 || std::memcmp(file.data(), kMagic, 8) != 0) {
      cache_note_ = "pipeline cache " + cache_file_.string() + " has a bad header; ignored";
    } else {
      std::memcpy(&size, file.data() + 8, 8);
      std::memcpy(&hash, file.data() + 16, 8);
      if (size != file.size() - 24) {
        cache_note_ = "pipeline cache " + cache_file_.string() + " is truncated; ignored";
      } else {
        blob.assign(file.begin() + 24, file.end());
        if (fnv1a(blob) != hash) {
          cache_note_ = "pipeline cache " + cache_file_.string() + " fails its checksum; ignored";
          blob.clear();
        }
      }
    }
  }
  VkPipelineCacheCreateInfo ci{VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO};
  ci.initialDataSize = blob.size();
  ci.pInitialData = blob.empty() ? nullptr : blob.data();
  if (vkCreatePipelineCache(ctx.device(), &ci, nullptr, &cache_) != VK_SUCCESS) {
    cache_note_ = "driver rejected the pipeline cache; starting empty";
    ci.initialDataSize = 0;
    ci.pInitialData = nullptr;
    vk_check(vkCreatePipelineCache(ctx.device(), &ci, nullptr, &cache_), "vkCreatePipelineCache");
  }
}

void KernelCache::save_cache() const {
  std::lock_guard lock(mutex_);
  size_t n = 0;
  if (vkGetPipelineCacheData(ctx_.device(), cache_, &n, nullptr) != VK_SUCCESS || n == 0) return;
  std::vector<char> blob(n);
  if (vkGetPipelineCacheData(ctx_.device(), cache_, &n, blob.data()) != VK_SUCCESS) return;
  blob.resize(n);
  std::error_code ec;
  std::filesystem::create_directories(cache_file_.parent_path(), ec);
  if (ec) return;  // a cache is an optimisation: no writable cache dir is not an error
  // Atomic replace: write a private temporary, then rename over the old file.
  auto tmp = cache_file_;
  tmp += ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out{tmp, std::ios::binary | std::ios::trunc};
    if (!out) return;
    uint64_t size = blob.size(), hash = fnv1a(blob);
    out.write(kMagic, 8);
    out.write(reinterpret_cast<const char*>(&size), 8);
    out.write(reinterpret_cast<const char*>(&hash), 8);
    out.write(blob.data(), std::streamsize(blob.size()));
    if (!out) { std::filesystem::remove(tmp, ec); return; }
  }
  std::filesystem::rename(tmp, cache_file_, ec);
  if (ec) std::filesystem::remove(tmp, ec);
}

KernelCache::~KernelCache() {
  save_cache();
  VkDevice d = ctx_.device();
  for (auto& [key, k] : kernels_) vkDestroyPipeline(d, k->pipeline, nullptr);
  for (auto& [name, m] : modules_) vkDestroyShaderModule(d, m.module, nullptr);
  for (auto& [n, l] : layouts_) vkDestroyPipelineLayout(d, l, nullptr);
  for (auto& [n, l] : set_layouts_) vkDestroyDescriptorSetLayout(d, l, nullptr);
  vkDestroyPipelineCache(d, cache_, nullptr);
}

VkDescriptorSetLayout KernelCache::set_layout(uint32_t bindings, uint64_t types) {
  const auto key = std::make_pair(bindings, types);
  if (auto it = set_layouts_.find(key); it != set_layouts_.end()) return it->second;
  std::vector<VkDescriptorSetLayoutBinding> b(bindings);
  for (uint32_t i = 0; i < bindings; ++i)
    b[i] = {i,
            (types >> i) & 1u          ? VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER
            : (types >> (32 + i)) & 1u ? VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER
                                       : VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
            1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
  VkDescriptorSetLayoutCreateInfo ci{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  ci.bindingCount = bindings;
  ci.pBindings = b.data();
  VkDescriptorSetLayout l;
  vk_check(vkCreateDescriptorSetLayout(ctx_.device(), &ci, nullptr, &l), "vkCreateDescriptorSetLayout");
  return set_layouts_[key] = l;
}

VkPipelineLayout KernelCache::pipeline_layout(uint32_t bindings, uint64_t types) {
  const auto key = std::make_pair(bindings, types);
  if (auto it = layouts_.find(key); it != layouts_.end()) return it->second;
  VkDescriptorSetLayout sl = set_layout(bindings, types);
  VkPushConstantRange pc{VK_SHADER_STAGE_COMPUTE_BIT, 0, kMaxPushConstantBytes};
  VkPipelineLayoutCreateInfo ci{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  ci.setLayoutCount = 1;
  ci.pSetLayouts = &sl;
  ci.pushConstantRangeCount = 1;
  ci.pPushConstantRanges = &pc;
  VkPipelineLayout l;
  vk_check(vkCreatePipelineLayout(ctx_.device(), &ci, nullptr, &l), "vkCreatePipelineLayout");
  return layouts_[key] = l;
}

const Kernel& KernelCache::get(const std::string& shader, uint32_t bindings, const std::vector<uint32_t>& spec,
                               uint32_t texel_bindings, uint32_t image_bindings) {
  std::lock_guard lock(mutex_);
  if (bindings < 32 && ((texel_bindings | image_bindings) >> bindings) != 0)
    throw Error("kernel '" + shader + "': a texel binding mask names a binding beyond its " + std::to_string(bindings));
  if (texel_bindings & image_bindings)
    throw Error("kernel '" + shader + "': a binding cannot be both a uniform and a storage texel buffer");
  const uint64_t types = uint64_t(texel_bindings) | uint64_t(image_bindings) << 32;
  ++requests_[shader];
  auto key = std::make_tuple(shader, spec, types);
  if (auto it = kernels_.find(key); it != kernels_.end()) {
    if (it->second->bindings != bindings)
      throw Error("kernel '" + shader + "' requested with " + std::to_string(bindings) + " bindings, built with " +
                  std::to_string(it->second->bindings));
    return *it->second;
  }
  VkShaderModule module;
  if (auto m = modules_.find(shader); m != modules_.end()) {
    module = m->second.module;
  } else {
    const EmbeddedShader* found = nullptr;
    for (const auto& s : embedded_shaders())
      if (s.name == shader) found = &s;
    if (!found) throw Error("no shader named '" + shader + "' is embedded in this build");
    VkShaderModuleCreateInfo ci{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
    ci.codeSize = found->words.size() * sizeof(uint32_t);
    ci.pCode = found->words.data();
    VkResult r = vkCreateShaderModule(ctx_.device(), &ci, nullptr, &module);
    if (r != VK_SUCCESS) throw Error("shader '" + shader + "': vkCreateShaderModule failed: " + vk_result_name(r));
    const ShaderInterface in = shader_interface(found->words);
    modules_[shader] = {module, in.spec_constants, in.writable_bindings};
  }
  // A spec struct (docs/kernels.md) lists every constant of its shader: a list of another
  // length belongs to another shader, or misses a constant_id.
  if (const uint32_t want = modules_[shader].spec_constants; !spec.empty() && spec.size() != want)
    throw Error("kernel '" + shader + "' given " + std::to_string(spec.size()) + " specialization constants, its shader " +
                (want ? "has constant_ids 0.." + std::to_string(want - 1) : std::string("has none")));
  std::vector<VkSpecializationMapEntry> entries(spec.size());
  for (uint32_t i = 0; i < spec.size(); ++i) entries[i] = {i, i * 4u, 4};
  VkSpecializationInfo si{uint32_t(entries.size()), entries.data(), spec.size() * 4, spec.data()};
  VkComputePipelineCreateInfo ci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  ci.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
  ci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  ci.stage.module = module;
  ci.stage.pName = "main";
  ci.stage.pSpecializationInfo = spec.empty() ? nullptr : &si;
  ci.layout = pipeline_layout(bindings, types);
  auto k = std::make_unique<Kernel>();
  k->shader = shader;
  k->spec = spec;
  k->bindings = bindings;
  k->texel_bindings = texel_bindings;
  k->image_bindings = image_bindings;
  k->writable_bindings = modules_[shader].writable_bindings;
  k->layout = ci.layout;
  k->set_layout = set_layout(bindings, types);
  {
    std::ostringstream what;
    what << "building shader '" << shader << "' with spec constants [";
    for (size_t i = 0; i < spec.size(); ++i) what << (i ? " " : "") << spec[i];
    what << "]";
    ctx_.set_activity(what.str());
  }
  VkResult r = vkCreateComputePipelines(ctx_.device(), cache_, 1, &ci, nullptr, &k->pipeline);
  ctx_.set_activity({});
  if (r != VK_SUCCESS) {
    std::ostringstream s;
    s << "shader '" << shader << "' failed to build into a pipeline (spec constants:";
    for (uint32_t v : spec) s << ' ' << v;
    s << "): " << vk_result_name(r);
    throw Error(s.str());
  }
  return *(kernels_[key] = std::move(k));
}

size_t KernelCache::pipeline_count() const {
  std::lock_guard lock(mutex_);
  return kernels_.size();
}

size_t KernelCache::requests(const std::string& shader) const {
  std::lock_guard lock(mutex_);
  const auto it = requests_.find(shader);
  return it == requests_.end() ? 0 : it->second;
}

}  // namespace epc
