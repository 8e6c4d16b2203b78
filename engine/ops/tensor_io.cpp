#include "engine/ops/tensor_io.hpp"

#include "engine/ops/op_common.hpp"

namespace epc::ops::detail {

bool texel_inputs(const Context& ctx, std::initializer_list<Tensor> inputs) {
  if (ctx.kernel_variant() != KernelVariant::Lanes8 || env_flag("EPC_TENSOR_IO_SSBO")) return false;
  for (const Tensor& t : inputs)
    if (!texel_buffer_fits(ctx, t, TexelFormat::RGBA32F)) return false;
  return true;
}

}  // namespace epc::ops::detail
