#pragma once
// The texel-buffer variants of the memory-bound kernels (shaders/common/tensor_io.glsl): a
// shader marked "// variant: texel" is also built as <name>_texel, whose EPC_INPUT tensors are
// RGBA32F uniform texel buffers.
#include <initializer_list>
#include <string>

#include "engine/context.hpp"
#include "engine/recorder.hpp"

namespace epc::ops::detail {

// Whether such a kernel reads `inputs` as texel buffers: on the lanes8 kernel variant
// (lavapipe, where a texel fetch is a SIMD gather and a storage-buffer load a loop over the
// lanes; GPUs coalesce storage-buffer loads and keep them) when every input fits an RGBA32F
// view (texel_buffer_fits), unless EPC_TENSOR_IO_SSBO is set (A/B runs and the tests).
bool texel_inputs(const Context& ctx, std::initializer_list<Tensor> inputs);

// The kernel of that choice: `name` or `name`_texel.
inline std::string io_kernel(const char* name, bool texel) { return texel ? std::string(name) + "_texel" : name; }

// The read binding of an input in that form.
inline Binding io_input(const Tensor& t, bool texel) {
  return {t, Access::Read, texel ? TexelFormat::RGBA32F : TexelFormat::None};
}

}  // namespace epc::ops::detail
