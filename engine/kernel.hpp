#pragma once
// Kernels: one compute pipeline per (shader, specialization constants), built on first use
// and cached in memory and, through a VkPipelineCache, on disk between runs.
// Every shader uses descriptor set 0 with storage buffers at bindings 0..n-1 and at most
// 128 bytes of push constants; specialization constant i is spec[i] (32-bit words).
// A binding whose bit is set in `texel_bindings` is a uniform texel buffer instead
// (`uniform samplerBuffer` / texelFetch in GLSL), one whose bit is set in `image_bindings` a
// storage texel buffer (`imageBuffer` / imageLoad, imageStore); both are bound through a
// VkBufferView (see Binding in recorder.hpp). On lavapipe (Mesa 22.3) a storage-buffer access
// whose address differs per lane is a per-lane loop with a branch and a bounds check per
// element, while texel fetches go through the sampler's branch-free SIMD fetch code.
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <tuple>
#include <vector>

#include <vulkan/vulkan.h>

namespace epc {

class Context;

struct Kernel {
  std::string shader;
  std::vector<uint32_t> spec;
  uint32_t bindings = 0;
  uint32_t texel_bindings = 0;  // bit i: binding i is a uniform texel buffer
  uint32_t image_bindings = 0;  // bit i: binding i is a storage texel buffer
  VkPipeline pipeline = VK_NULL_HANDLE;
  VkPipelineLayout layout = VK_NULL_HANDLE;
  VkDescriptorSetLayout set_layout = VK_NULL_HANDLE;
};

constexpr uint32_t kMaxPushConstantBytes = 128;

// Specialization constants are 32-bit words; floats are passed by their bits.
uint32_t spec_float(float f);

class KernelCache {
 public:
  explicit KernelCache(Context& ctx);
  ~KernelCache();  // writes the pipeline cache back to disk
  KernelCache(const KernelCache&) = delete;
  KernelCache& operator=(const KernelCache&) = delete;

  const Kernel& get(const std::string& shader, uint32_t bindings, const std::vector<uint32_t>& spec = {},
                    uint32_t texel_bindings = 0, uint32_t image_bindings = 0);

  size_t pipeline_count() const;
  // How often get() was asked for this shader (any spec): shows which variant an op recorded.
  size_t requests(const std::string& shader) const;
  const std::filesystem::path& cache_file() const { return cache_file_; }
  // Why the on-disk cache was not used at start-up, empty when it was (or did not exist).
  const std::string& cache_load_note() const { return cache_note_; }
  void save_cache() const;

  // Where the pipeline cache lives: $XDG_CACHE_HOME/epc or ~/.cache/epc (or EPC_CACHE_DIR).
  static std::filesystem::path default_cache_dir();

 private:
  // types: texel_bindings | image_bindings << 32
  VkDescriptorSetLayout set_layout(uint32_t bindings, uint64_t types);
  VkPipelineLayout pipeline_layout(uint32_t bindings, uint64_t types);

  Context& ctx_;
  mutable std::mutex mutex_;
  VkPipelineCache cache_ = VK_NULL_HANDLE;
  std::filesystem::path cache_file_;
  std::string cache_note_;
  std::map<std::pair<uint32_t, uint64_t>, VkDescriptorSetLayout> set_layouts_;  // (bindings, types)
  std::map<std::pair<uint32_t, uint64_t>, VkPipelineLayout> layouts_;
  std::map<std::tuple<std::string, std::vector<uint32_t>, uint64_t>, std::unique_ptr<Kernel>> kernels_;
  std::map<std::string, VkShaderModule> modules_;
  std::map<std::string, size_t> requests_;
};

}  // namespace epc
