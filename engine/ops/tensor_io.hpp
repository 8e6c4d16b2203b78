#pragma once
// The texel-buffer variants of the memory-bound kernels (shaders/common/tensor_io.glsl): a
// shader marked "// variant: texel" is also built as <name>_texel, whose EPC_INPUT tensors are
// RGBA32F uniform texel buffers.
#include <initializer_list>
#include <string>
#include <vector>

#include "engine/context.hpp"
#include "engine/kernel.hpp"
#include "engine/recorder.hpp"

namespace epc::ops::detail {

// Whether such a kernel reads `inputs` as texel buffers: on the lanes8 kernel variant
// (lavapipe, where a texel fetch is a SIMD gather and a storage-buffer load a loop over the
// lanes; GPUs coalesce storage-buffer loads and keep them) when every input fits an RGBA32F
// view (texel_buffer_fits), unless EPC_TENSOR_IO_SSBO is set (A/B runs and the tests).
bool texel_inputs(const Context& ctx, std::initializer_list<Tensor> inputs);

// The kernel of that choice: `shader` with `bindings` bindings, or its _texel variant, whose
// bindings `inputs` are the texel buffers.
inline const Kernel& io_kernel(Context& ctx, const char* shader, uint32_t bindings, bool texel,
                               std::initializer_list<uint32_t> inputs, const std::vector<uint32_t>& spec = {}) {
  return ctx.kernels().get(texel ? std::string(shader) + "_texel" : std::string(shader), bindings, spec,
                           texel ? binding_bits(inputs) : 0);
}
inline const Kernel& io_kernel(Context& ctx, const char* shader, uint32_t bindings, bool texel,
                               std::initializer_list<uint32_t> inputs, const KernelSpec auto& spec) {
  return io_kernel(ctx, shader, bindings, texel, inputs, spec.constants());
}

// The read binding of an input in that form.
inline Binding io_input(const Tensor& t, bool texel) {
  return {t, Access::Read, texel ? TexelFormat::RGBA32F : TexelFormat::None};
}

}  // namespace epc::ops::detail
