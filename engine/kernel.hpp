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
#include <bit>
#include <concepts>
#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <tuple>
#include <type_traits>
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
  // bit i: the shader can write binding i (not readonly), even where a specialization constant
  // removes the store: synchronization validation counts such a binding as written.
  uint32_t writable_bindings = 0;
  VkPipeline pipeline = VK_NULL_HANDLE;
  VkPipelineLayout layout = VK_NULL_HANDLE;
  VkDescriptorSetLayout set_layout = VK_NULL_HANDLE;
};

constexpr uint32_t kMaxPushConstantBytes = 128;

// ---- How ops name what they pass to a kernel (docs/kernels.md, "The C++ side") ----------
// Specialization constants: a spec struct per kernel, declared next to the op that records
// it, with named members and constants() listing them in the order of the shader's
// constant_ids:
//   struct ResizeSpec {  // shaders/resize.comp
//     uint32_t mode = 0;   // MODE: 0 bilinear, 1 nearest
//     bool vec4 = false;   // VEC4: W2 % 4 == 0
//     std::vector<uint32_t> constants() const { return spec_words(mode, vec4); }
//   };
//   kernels().get("resize", 2, ResizeSpec{.mode = mode, .vec4 = W2 % 4 == 0});

// One constant as its 32-bit word: a bool as VkBool32 (0 or 1), an enum by its value, a float
// by its bits, a 32-bit integer as it is; anything wider does not compile.
template <class T>
constexpr uint32_t spec_word(T v) {
  if constexpr (std::is_same_v<T, bool>) {
    return v ? 1u : 0u;
  } else if constexpr (std::is_enum_v<T>) {
    static_assert(sizeof(T) <= 4, "a specialization constant is a 32-bit word");
    return static_cast<uint32_t>(v);
  } else if constexpr (std::is_same_v<T, float>) {
    return std::bit_cast<uint32_t>(v);
  } else {
    static_assert(std::is_integral_v<T> && sizeof(T) == 4, "a specialization constant is a 32-bit word");
    return static_cast<uint32_t>(v);
  }
}
// The words of constant_ids 0, 1, ... in order.
template <class... T>
std::vector<uint32_t> spec_words(T... v) {
  return {spec_word(v)...};
}

template <class S>
concept KernelSpec = requires(const S& s) {
  { s.constants() } -> std::same_as<std::vector<uint32_t>>;
};

// Binding indices as get()'s texel_bindings / image_bindings mask: binding_bits({0, 1}).
constexpr uint32_t binding_bits(std::initializer_list<uint32_t> bindings) {
  uint32_t bits = 0;
  for (uint32_t b : bindings) bits |= 1u << b;
  return bits;
}

class KernelCache {
 public:
  explicit KernelCache(Context& ctx);
  ~KernelCache();  // writes the pipeline cache back to disk
  KernelCache(const KernelCache&) = delete;
  KernelCache& operator=(const KernelCache&) = delete;

  const Kernel& get(const std::string& shader, uint32_t bindings, const std::vector<uint32_t>& spec = {},
                    uint32_t texel_bindings = 0, uint32_t image_bindings = 0);
  // The same with a kernel's spec struct (above): how ops call it.
  const Kernel& get(const std::string& shader, uint32_t bindings, const KernelSpec auto& spec,
                    uint32_t texel_bindings = 0, uint32_t image_bindings = 0) {
    return get(shader, bindings, spec.constants(), texel_bindings, image_bindings);
  }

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
  struct Module {
    VkShaderModule module = VK_NULL_HANDLE;
    uint32_t spec_constants = 0;     // 1 + the highest constant_id
    uint32_t writable_bindings = 0;  // bit i: the shader can write binding i
  };
  std::map<std::string, Module> modules_;
  std::map<std::string, size_t> requests_;
};

}  // namespace epc
